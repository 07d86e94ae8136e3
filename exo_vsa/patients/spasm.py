"""Spasm event: an involuntary torque step at one joint, with smooth rise and fall."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from exo_vsa.exceptions import ParameterError
from exo_vsa.patients._checks import scalar
from exo_vsa.patients.model import PatientModel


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
    """

    joint: int = 3
    onset: float = 2.0
    duration: float = 1.0
    torque: float = 15.0
    rise_time: float = 0.05

    def __post_init__(self) -> None:
        if not (isinstance(self.joint, int) and self.joint >= 0):
            raise ParameterError("joint", self.joint, "a joint index >= 0")
        scalar("onset", self.onset, 0.0)
        scalar("duration", self.duration, 0.0)
        scalar("torque", self.torque, -math.inf)
        scalar("rise_time", self.rise_time, 0.0)
        if self.rise_time > self.duration:
            raise ParameterError("rise_time", self.rise_time, f"<= duration = {self.duration} s")


def spasm_profile(params: SpasmParams, t: float) -> float:
    """Spasm torque at time ``t`` [N·m]: raised-cosine rise, plateau, raised-cosine fall."""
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
    """A torque step at one joint (see :class:`SpasmParams`).

    Args:
        params: The spasm (defaults cite their sources).
    """

    name = "spasm"

    def __init__(self, params: SpasmParams | None = None) -> None:
        self.params = params or SpasmParams()
        self._out = np.zeros(self.params.joint + 1)

    def reset(self, exo: Any) -> None:
        n = len(exo.joint_names)
        if self.params.joint >= n:
            raise ParameterError("joint", self.params.joint, f"an index in [0, {n - 1}]")
        self._out = np.zeros(n)

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        self._out[self.params.joint] = spasm_profile(self.params, t)
        return self._out
