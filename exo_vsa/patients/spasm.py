"""Spasm event: an involuntary torque step at one joint, with smooth rise and fall.

By default the spasm is an ideal torque source: its torque does not depend on how the joint
moves. A real contraction's does: the muscle's torque falls as the joint yields in the direction
it pulls (its stiffness, which grows linearly with the active torque: Bennett, Exp. Brain Res.
95, 1993, elbow). ``SpasmParams.stiffness`` models that: with activation ``a(t)`` (the
raised-cosine profile, 0..1) and ``q_0`` the joint angle at onset,

.. math::
    \\tau = a(t) \\mathrm{sign}(T) \\max(0, |T| - K_m \\mathrm{sign}(T) (q - q_0))

so a drive that holds the joint rigidly meets the full ``T``, one that yields by ``|T| / K_m``
meets none (the muscle only pulls), and one that stretches the muscle meets more.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from exo_vsa.exceptions import ParameterError
from exo_vsa.patients.model import PatientModel
from exo_vsa.validation import scalar


@dataclass(frozen=True)
class SpasmParams:
    """One spasm.

    Attributes:
        joint: Index of the joint in actuated order (default 3, the elbow).
        onset: Start time [s] (default 2.0).
        duration: Time at full torque plus the rise [s] (default 1.0: flexor spasms last
            about 1 s, Kawamura et al. 1997 / clinical Penn spasm scale "brief").
        torque: Peak torque [N·m], signed (default +15 N·m elbow flexion: flexor spasms of
            10-20 N·m at the elbow are reported after stroke and SCI; Dietz & Sinkjaer,
            Lancet Neurol. 6, 2007, review of spastic movement disorder).
        rise_time: Raised-cosine rise and fall time [s] (default 0.05 s: twitch contraction
            time of human muscle 50-100 ms, Buller et al. 1960s; chosen at the fast end).
        stiffness: The contracting muscle's own stiffness K_m [N·m/rad] (module docstring).
            Default 0: an ideal torque source (the spasm torque whatever the joint does). Elbow
            stiffness at 10-20 N·m of flexor torque is of the order of tens of N·m/rad and
            grows linearly with the torque (Bennett 1993); e.g. 40 N·m/rad: a 15 N·m spasm
            spends itself over 0.375 rad (21 deg) of yield.
    """

    joint: int = 3
    onset: float = 2.0
    duration: float = 1.0
    torque: float = 15.0
    rise_time: float = 0.05
    stiffness: float = 0.0

    def __post_init__(self) -> None:
        if not (isinstance(self.joint, int) and self.joint >= 0):
            raise ParameterError("joint", self.joint, "a joint index >= 0")
        scalar("onset", self.onset, 0.0)
        scalar("duration", self.duration, 0.0)
        scalar("torque", self.torque, -math.inf)
        scalar("rise_time", self.rise_time, 0.0)
        scalar("stiffness", self.stiffness, 0.0)
        if self.rise_time > self.duration:
            raise ParameterError("rise_time", self.rise_time, f"<= duration = {self.duration} s")


def spasm_profile(params: SpasmParams, t: float) -> float:
    """Spasm torque at time ``t`` [N·m] with the joint held at its onset angle: raised-cosine
    rise, plateau, raised-cosine fall."""
    start, rise = params.onset, params.rise_time
    end = start + params.duration
    if t <= start or t >= end + rise:
        return 0.0
    if rise > 0.0 and t < start + rise:
        return params.torque * 0.5 * (1.0 - math.cos(math.pi * (t - start) / rise))
    if t <= end:
        return params.torque
    return params.torque * 0.5 * (1.0 + math.cos(math.pi * (t - end) / rise))


class SpasmEvent(PatientModel):
    """A torque step at one joint (see :class:`SpasmParams`), optionally yielding with the
    joint (``SpasmParams.stiffness``, module docstring).

    Args:
        params: The spasm (defaults cite their sources).

    Attributes:
        onset_angle: The joint angle when the spasm began [rad]; recorded only for a yielding
            spasm (``stiffness > 0``), None before its onset and for a torque source.
    """

    name = "spasm"

    def __init__(self, params: SpasmParams | None = None) -> None:
        self.params = params or SpasmParams()
        self._out = np.zeros(self.params.joint + 1)
        self.onset_angle: float | None = None

    def reset(self, exo: Any) -> None:
        n = len(exo.joint_names)
        if self.params.joint >= n:
            raise ParameterError("joint", self.params.joint, f"an index in [0, {n - 1}]")
        self._out = np.zeros(n)
        self.onset_angle = None

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        p = self.params
        value = spasm_profile(p, t)
        if value != 0.0 and p.stiffness > 0.0:
            angle = float(q[p.joint])
            if self.onset_angle is None:
                self.onset_angle = angle
            # the muscle's torque falls as the joint yields the way it pulls (activation
            # scales torque and stiffness alike); it only pulls
            direction = 1.0 if p.torque > 0.0 else -1.0
            activation = value / p.torque
            yielded = direction * (angle - self.onset_angle)
            value = activation * direction * max(0.0, abs(p.torque) - p.stiffness * yielded)
        self._out[p.joint] = value
        return self._out
