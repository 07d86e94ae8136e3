"""Base class of rehabilitation tasks: what a task hands the allocator and the actuators.

Each tick (1 kHz) the simulator asks the task for the joint equilibrium ``q_eq`` [rad] and the
feed-forward torque ``tau_ff`` [N·m] that every joint's cascade PI renders through its physical
spring, ``tau = tau_ff + k (q_eq - q)`` (reference section 4); at the allocator rate it asks for
the :class:`~exo_vsa.allocation.ImpedanceTarget` (Cartesian stiffness at the hand, wrench, joint
torque, joint stiffness) from which the allocator chooses ``k`` inside each actuator's envelope.
Until the next solve, each tick's ``tau_ff`` is limited to the torque that stiffness can hold
(``ImpedanceAllocator.torque_limit``; logged as ``torque_cut`` when it acts).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np

from exo_vsa.allocation import ImpedanceTarget
from exo_vsa.patients.model import NoPatient, PatientModel


class Task(ABC):
    """A rehabilitation task (therapy mode).

    Lifecycle: :meth:`setup` once (precompute references there, not per tick), then per tick
    :meth:`command` (every 1 ms) and :meth:`target` (at the allocator rate), then
    :meth:`metrics` once on the finished log.
    """

    #: Command-line id (e.g. ``"assist-reaching"``).
    name: ClassVar[str] = "task"
    #: One-line description shown by ``exo-vsa demo --list``.
    summary: ClassVar[str] = ""
    #: Default duration [s].
    default_duration: ClassVar[float] = 10.0

    def setup(self, exo: Any, duration: float, dt: float) -> np.ndarray:
        """Prepare for a run; return the initial configuration [rad] (default: exo.neutral()).

        Args:
            exo: The ``ExoModel``.
            duration: Run duration [s].
            dt: Control period [s].
        """
        self.exo = exo
        self.duration = duration
        self.dt = dt
        return np.asarray(exo.neutral(), dtype=float)

    def patient(self) -> PatientModel:
        """The patient model this task is meant to run with by default."""
        return NoPatient()

    @abstractmethod
    def target(self, t: float, q: np.ndarray, v: np.ndarray) -> ImpedanceTarget:
        """The impedance target for the allocator at time ``t`` [s] (allocator rate).

        Return the same object while nothing changes: the allocator caches per target.
        """

    @abstractmethod
    def command(self, t: float, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(q_eq [rad], tau_ff [N·m])`` for every actuated joint at time ``t`` [s] (1 kHz)."""

    def reference(self, t: float) -> tuple[np.ndarray | None, np.ndarray | None]:
        """``(joint reference [rad] or None, hand reference [m] or None)`` at ``t``, for the
        tracking metrics and plots."""
        return None, None

    def external_wrench(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray | None:
        """A wrench applied to the hand by the environment [N, N·m] (6,), world-aligned, or
        None (default)."""
        return None

    def metrics(self, log: Any) -> dict[str, Any]:
        """Task-specific metrics added to ``metrics.json`` (default none)."""
        return {}
