"""Base class of behavioural patient models: the joint torques the patient's arm produces.

A patient model answers one question each simulation tick: which torques do the patient's
muscles and tissues apply at the actuated joints [N·m], given time and state. The simulator
adds them to the exoskeleton's spring torques in Pinocchio's forward dynamics of exo + arm, and
subtracts them from the arm's inverse dynamics to get the interaction torque.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np


class PatientModel(ABC):
    """The torques a patient's arm applies at the actuated joints.

    Subclass and implement :meth:`torque`. It is called every tick (1 kHz), so keep it cheap:
    Python floats or a few numpy operations, no allocation-heavy work.
    """

    #: Short name used in logs and metrics.
    name: str = "patient"

    def reset(self, exo: Any) -> None:  # noqa: B027 - optional hook
        """Prepare for a run on ``exo`` (an ``ExoModel``); called once before the first tick."""

    @abstractmethod
    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Joint torques the patient applies [N·m], shape (n_actuated,), actuated-joint order.

        Args:
            t: Simulated time [s].
            q: Configuration of the combined model [rad].
            v: Velocity [rad/s].
        """


class NoPatient(PatientModel):
    """No muscle or tissue torques (a passive, frictionless arm or no arm at all)."""

    name = "none"

    def reset(self, exo: Any) -> None:
        self._zeros = np.zeros(len(exo.joint_names))

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return self._zeros
