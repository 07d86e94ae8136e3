"""Relaxed arm: passive joint stiffness and damping of the patient's tissues.

The passive moment at each joint is a weak linear spring about a rest posture, viscous damping,
and two exponential stops that stiffen toward the ends of the anatomical range (the
double-exponential form of Esteki & Mansour 1997 and Riener & Edrich 1999):

.. math::
    \\tau = -k (q - q_0) - b \\dot q
            + A_l e^{-B (q - q_l)} - A_u e^{B (q - q_u)}
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from exo_vsa._numba import field_names, records
from exo_vsa.exceptions import ParameterError
from exo_vsa.patients.kernels import PASSIVE_JOINT, passive_torque
from exo_vsa.patients.model import PatientModel
from exo_vsa.validation import check_joint_count, check_state, per_joint


@dataclass(frozen=True)
class PassiveArmParams:
    """Passive joint properties, one entry per actuated joint (abduction, flexion, rotation,
    elbow for the exoskeleton).

    Attributes:
        rest: Rest posture q_0 [rad], where the linear passive moment vanishes. Default
            (0.17, 0.26, 0.0, 1.22) rad = (10, 15, 0, 70) deg: the relaxed posture of the
            hanging arm with the elbow semi-flexed (Esteki & Mansour 1997 found the elbow's
            passive moment crossing zero near 70 deg of flexion).
        stiffness: Mid-range passive stiffness k [N·m/rad]. Default (2.0, 2.0, 1.0, 1.5): the
            elbow's mid-range passive stiffness is 1-2 N·m/rad (Wiegner & Watts, J. Biomech. 19,
            1986; Esteki & Mansour, J. Biomech. 30, 1997); shoulder of the same order
            (Zatsiorsky, *Kinetics of Human Motion*, 2002, ch. 7; chosen, not measured here).
        damping: Viscous damping b [N·m·s/rad]. Default (0.5, 0.5, 0.3, 0.3): passive elbow
            damping 0.1-1 N·m·s/rad (Wiegner & Watts 1986; Lin & Rymer, J. Neurophysiol. 1991).
        lower: Start of the lower exponential stop q_l [rad]. Default (-0.35, -0.87, -1.40, 0.09)
            = (-20, -50, -80, 5) deg, 10 deg inside the URDF's anatomical limits (AAOS).
        upper: Start of the upper exponential stop q_u [rad]. Default (2.97, 2.97, 1.05, 2.44)
            = (170, 170, 60, 140) deg, 10 deg inside the anatomical limits.
        stop_amplitude: A [N·m] of both exponential stops. Default 0.5 N·m (Esteki & Mansour
            1997, elbow double exponential: moments of a few N·m at the last 10 deg).
        stop_rate: B [1/rad]. Default 12 /rad: the moment grows e-fold every ~5 deg near the end
            of range (Esteki & Mansour 1997; Riener & Edrich, J. Biomech. 32, 1999, report
            exponents of 5-20 /rad for the lower limb).
    """

    rest: tuple[float, ...] = (0.17, 0.26, 0.0, 1.22)
    stiffness: tuple[float, ...] = (2.0, 2.0, 1.0, 1.5)
    damping: tuple[float, ...] = (0.5, 0.5, 0.3, 0.3)
    lower: tuple[float, ...] = (-0.35, -0.87, -1.40, 0.09)
    upper: tuple[float, ...] = (2.97, 2.97, 1.05, 2.44)
    stop_amplitude: float = 0.5
    stop_rate: float = 12.0
    _arrays: dict[str, np.ndarray] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        arrays = {
            "rest": per_joint("rest", self.rest, -np.inf),
            "stiffness": per_joint("stiffness", self.stiffness),
            "damping": per_joint("damping", self.damping),
            "lower": per_joint("lower", self.lower, -np.inf),
            "upper": per_joint("upper", self.upper, -np.inf),
        }
        n = arrays["rest"].size
        for name, array in arrays.items():
            check_joint_count(name, array, n)
        if (arrays["lower"] >= arrays["upper"]).any():
            raise ParameterError("lower", self.lower, "below upper, joint by joint [rad]")
        per_joint("stop_amplitude", [self.stop_amplitude])
        per_joint("stop_rate", [self.stop_rate])
        object.__setattr__(self, "_arrays", arrays)

    def array(self, name: str) -> np.ndarray:
        """A per-joint parameter as a float array (read-only copy not made: do not modify)."""
        return self._arrays[name]


class RelaxedArm(PatientModel):
    """A relaxed (passive) arm: tissue stiffness, damping and end-of-range stops, no muscle
    activity.

    Args:
        params: Passive joint properties (defaults cite their sources).
    """

    name = "relaxed"

    def __init__(self, params: PassiveArmParams | None = None) -> None:
        self.params = params or PassiveArmParams()
        p = self.params
        self._rest = p.array("rest")
        self._stiffness = p.array("stiffness")
        self._damping = p.array("damping")
        self._lower = p.array("lower")
        self._upper = p.array("upper")
        self._amplitude = p.stop_amplitude
        self._rate = p.stop_rate
        self._out = np.zeros(self._rest.size)
        self._rows = records(PASSIVE_JOINT, self._rest.size)
        for name in field_names(PASSIVE_JOINT):
            self._rows[name] = getattr(self, f"_{name}")

    def reset(self, exo: Any) -> None:
        check_joint_count("rest", self._rest, len(exo.joint_names))

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        out = self._out
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        check_state(q, v, out.shape[0])
        passive_torque(self._rows, self._amplitude, self._rate, q, v, out)
        return out
