"""Spasticity: a velocity-dependent stretch reflex above a velocity threshold.

Lance (1980) defines spasticity as "a velocity-dependent increase in tonic stretch reflexes".
Each joint has a spastic muscle group stretched by motion in one direction (``stretch_sign``
+1: stretched by positive joint velocity). When its stretch velocity
``w = stretch_sign * v`` exceeds the threshold ``w_th`` the reflex resists the stretch:

.. math::
    \\tau = -\\mathrm{sign}\\; K_s \\max(0, w - w_{th})

Below the threshold the reflex is silent (no torque).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from exo_vsa.exceptions import ParameterError
from exo_vsa.patients.model import PatientModel
from exo_vsa.validation import check_joint_count, per_joint


@dataclass(frozen=True)
class SpasticityParams:
    """Stretch-reflex parameters per actuated joint (typical post-stroke flexor synergy:
    shoulder adductors, internal rotators, elbow flexors).

    Attributes:
        gain: Reflex gain K_s [N·m·s/rad]; 0 = no spasticity at that joint. Default
            (1.0, 0.0, 0.5, 1.5): reflex torques of a few N·m at 1-3 rad/s stretch in spastic
            elbows (McCrea, Eng & Hodgson, J. Biomech. 36, 2003; Lindberg et al., J. Neurosci.
            Methods 194, 2011, NeuroFlexor neural component 2-10 N at 236 deg/s), modified
            Ashworth 1+ to 2.
        threshold: Stretch-velocity threshold w_th [rad/s]. Default (0.9, 0.9, 0.9, 0.6):
            dynamic stretch-reflex thresholds of 30-60 deg/s in spastic elbow flexors (Levin &
            Feldman, Brain Res. 657, 1994; Calota et al., Clin. Neurophysiol. 119, 2008).
        stretch_sign: +1 if the spastic muscle is stretched by positive joint velocity, -1 if by
            negative. Default (+1, -1, -1, -1): abduction stretches the adductors, flexion
            extension (negative) stretches the flexors, external rotation (negative) stretches
            the internal rotators, elbow extension (negative) stretches the elbow flexors.
    """

    gain: tuple[float, ...] = (1.0, 0.0, 0.5, 1.5)
    threshold: tuple[float, ...] = (0.9, 0.9, 0.9, 0.6)
    stretch_sign: tuple[float, ...] = (1.0, -1.0, -1.0, -1.0)
    _arrays: dict[str, np.ndarray] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        arrays = {
            "gain": per_joint("gain", self.gain),
            "threshold": per_joint("threshold", self.threshold),
            "stretch_sign": per_joint("stretch_sign", self.stretch_sign, -np.inf),
        }
        for name, array in arrays.items():
            check_joint_count(name, array, arrays["gain"].size)
        if not np.isin(arrays["stretch_sign"], (-1.0, 1.0)).all():
            raise ParameterError("stretch_sign", self.stretch_sign, "entries +1 or -1")
        object.__setattr__(self, "_arrays", arrays)

    def array(self, name: str) -> np.ndarray:
        """A per-joint parameter as a float array (shared: do not modify)."""
        return self._arrays[name]


class Spasticity(PatientModel):
    """Velocity-dependent stretch reflex (Lance 1980) with a threshold, per joint.

    Args:
        params: Reflex gains, thresholds and directions (defaults cite their sources).
    """

    name = "spasticity"

    def __init__(self, params: SpasticityParams | None = None) -> None:
        self.params = params or SpasticityParams()
        self._gain = self.params.array("gain")
        self._threshold = self.params.array("threshold")
        self._sign = self.params.array("stretch_sign")
        self._out = np.zeros(self._gain.size)
        self._rows = [
            (float(a), float(b), float(c))
            for a, b, c in zip(self._sign, self._threshold, self._gain, strict=True)
        ]

    def reset(self, exo: Any) -> None:
        check_joint_count("gain", self._gain, len(exo.joint_names))

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        out, rates = self._out, v.tolist()
        # Python floats: faster than numpy ufuncs on 4 elements (called at 1 kHz)
        for j, (sign, threshold, gain) in enumerate(self._rows):
            excess = sign * rates[j] - threshold  # stretch velocity above threshold [rad/s]
            out[j] = -sign * gain * excess if excess > 0.0 else 0.0
        return out
