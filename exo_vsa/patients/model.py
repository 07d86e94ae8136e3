"""Base class of behavioural patient models: the joint torques the patient's arm produces.

A patient model answers one question each simulation tick: which torques do the patient's
muscles and tissues apply at the actuated joints [N·m], given time and state. The simulator
adds them to the exoskeleton's spring torques in Pinocchio's forward dynamics of exo + arm, and
subtracts them from the arm's inverse dynamics to get the interaction torque.

Writing one (the README's "Your own task and patient" shows a whole example)::

    class Tremor(PatientModel):
        name = "tremor"

        def __init__(self, amplitude: float, frequency: float) -> None:
            self.amplitude, self.frequency = amplitude, frequency  # [N·m], [Hz]

        def reset(self, exo) -> None:
            super().reset(exo)  # sets self.n_joints and self.torque_buffer
            self.phase = 2.0 * math.pi * self.frequency

        def torque(self, t, q, v):
            self.torque_buffer[:] = self.amplitude * math.sin(self.phase * t)
            return self.torque_buffer

Models combine: ``task.patient().plus(Tremor(0.5, 5.0))`` or, for the commonest case,
``task.patient().with_spasticity()``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, Any

import numpy as np

from exo_vsa.exceptions import PatientTypeError

if TYPE_CHECKING:
    from exo_vsa.patients.composite import CompositePatient
    from exo_vsa.patients.spasticity import SpasticityParams


class PatientModel(ABC):
    """The torques a patient's arm applies at the actuated joints.

    Subclass and implement :meth:`torque`. It is called every tick (1 kHz), so keep it cheap:
    Python floats or a few numpy operations, no allocation-heavy work: write into
    :attr:`torque_buffer` (allocated by :meth:`reset`) and return it.

    Attributes:
        name: Short name used in logs and metrics.
        n_joints: Actuated joints of the arm of the current run (set by :meth:`reset`).
        torque_buffer: A zeroed (n_joints,) array [N·m] a subclass may fill and return from
            :meth:`torque` (set by :meth:`reset`).
    """

    name: str = "patient"
    n_joints: int = 0

    def reset(self, exo: Any) -> None:
        """Prepare for a run on ``exo`` (an ``ExoModel``); called once before the first tick.

        The base sets :attr:`n_joints` and :attr:`torque_buffer`; a subclass that overrides it
        calls ``super().reset(exo)`` first, then checks its per-joint parameters against
        ``self.n_joints`` (raise :class:`~exo_vsa.exceptions.ParameterError`).
        """
        self.n_joints = len(exo.joint_names)
        self.torque_buffer = np.zeros(self.n_joints)

    @abstractmethod
    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Joint torques the patient applies [N·m], shape (n_actuated,), actuated-joint order.

        Args:
            t: Simulated time [s].
            q: Configuration of the combined model [rad].
            v: Velocity [rad/s].
        """

    def plus(self, *others: PatientModel) -> CompositePatient:
        """This model and ``others`` together (their torques add)."""
        from exo_vsa.patients.composite import CompositePatient

        return CompositePatient([self, *others])

    def with_spasticity(self, params: SpasticityParams | None = None) -> CompositePatient:
        """This model plus a velocity-dependent stretch reflex (:class:`Spasticity`, its
        defaults cite their sources), e.g. ``task.patient().with_spasticity()``."""
        from exo_vsa.patients.spasticity import Spasticity

        return self.plus(Spasticity(params))


def check_patient_model(value: Any) -> PatientModel:
    """``value`` if it is a :class:`PatientModel`, else :class:`PatientTypeError` (which names
    the body-size type when that is what was passed)."""
    if not isinstance(value, PatientModel):
        raise PatientTypeError(value)
    return value


class NoPatient(PatientModel):
    """No muscle or tissue torques (a passive, frictionless arm or no arm at all)."""

    name = "none"

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return self.torque_buffer
