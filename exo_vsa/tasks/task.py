"""Base class of rehabilitation tasks: what a task hands the allocator and the actuators.

Each tick (1 kHz) the simulator asks the task for the joint equilibrium ``q_eq`` [rad] and the
feed-forward torque ``tau_ff`` [N·m] that every joint's cascade PI renders through its physical
spring, ``tau = tau_ff + k (q_eq - q)`` (reference section 4); at the allocator rate it asks for
the :class:`~exo_vsa.allocation.ImpedanceTarget` (Cartesian stiffness at the hand, wrench, joint
torque, joint stiffness) from which the allocator chooses ``k`` inside each actuator's envelope.
Until the next solve, each tick's ``tau_ff`` is limited to the torque that stiffness can hold
(``ImpedanceAllocator.torque_limit``; logged as ``torque_cut`` when it acts).

Writing a task (the README's "Your own task and patient" and ``demos/custom_task_and_patient.py``
show a whole one): subclass :class:`Task` (or :class:`~exo_vsa.tasks.ReferenceTask` for a task
that follows a precomputed reference), call :meth:`Task.prepare` first in :meth:`Task.setup`,
and implement :meth:`Task.target` and :meth:`Task.command`. Everything a subclass needs is
public: :attr:`Task.exo`, :attr:`Task.n`, :attr:`Task.gravity_models`, the reference helpers
of :class:`~exo_vsa.tasks.ReferenceTask` and :class:`~exo_vsa.tasks.TargetCache`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np

from exo_vsa.allocation import ImpedanceTarget
from exo_vsa.exceptions import TaskArmError
from exo_vsa.patients.model import NoPatient, PatientModel
from exo_vsa.tasks.gravity import GravityModels


class Task(ABC):
    """A rehabilitation task (therapy mode).

    Lifecycle: :meth:`setup` once (precompute references there, not per tick), then per tick
    :meth:`command` (every 1 ms) and :meth:`target` (at the allocator rate), then
    :meth:`metrics` once on the finished log.

    Attributes (set by :meth:`prepare`, hence available from :meth:`setup` on):
        exo: The ``ExoModel`` of the run.
        duration: Run duration [s].
        dt: Control period [s].
        n: Number of actuated joints (the length of ``q_eq``, ``tau_ff`` and joint targets).
        gravity_models: :class:`~exo_vsa.tasks.gravity.GravityModels` of ``exo`` (gravity of
            exo + arm, the arm alone, the exo alone; its own ``pin.Data``).
    """

    #: Command-line id (e.g. ``"assist-reaching"``).
    name: ClassVar[str] = "task"
    #: One-line description shown by ``exo-vsa demo --list``.
    summary: ClassVar[str] = ""
    #: Default duration [s].
    default_duration: ClassVar[float] = 10.0
    #: Why the task needs the exoskeleton with a patient's arm, or None if any fixed-base arm
    #: the simulator accepts will do (checked by :meth:`prepare`).
    needs_exoskeleton: ClassVar[str | None] = None

    exo: Any
    duration: float
    dt: float
    n: int
    gravity_models: GravityModels

    def prepare(self, exo: Any, duration: float, dt: float) -> None:
        """Store the run's ``exo``, ``duration`` [s], ``dt`` [s], ``n`` and ``gravity_models``.

        Call it first in :meth:`setup`.

        Raises:
            TaskArmError: :attr:`needs_exoskeleton` is set and ``exo`` is another arm.
        """
        if self.needs_exoskeleton is not None and not getattr(exo, "is_exoskeleton", False):
            raise TaskArmError(self.name, tuple(exo.joint_names), self.needs_exoskeleton)
        self.exo = exo
        self.duration = duration
        self.dt = dt
        self.n = len(exo.joint_names)
        self.gravity_models = GravityModels(exo)

    def setup(self, exo: Any, duration: float, dt: float) -> np.ndarray:
        """Prepare for a run; return the initial configuration [rad] (default: exo.neutral()).

        Args:
            exo: The ``ExoModel``.
            duration: Run duration [s].
            dt: Control period [s].
        """
        self.prepare(exo, duration, dt)
        return np.asarray(exo.neutral(), dtype=float)

    @property
    def wears_arm(self) -> bool:
        """True unless the task was set up on an arm without a patient's arm (e.g. a UR5);
        the built-in tasks' default patients need the arm, and are :class:`NoPatient` there."""
        exo = getattr(self, "exo", None)
        return exo is None or getattr(exo, "arm_model", None) is not None

    def patient(self) -> PatientModel:
        """The patient model this task is meant to run with by default (here none)."""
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

    def equilibrium_rate(self, t: float) -> np.ndarray | None:
        """The rate [rad/s] (n,) of the equilibrium :meth:`command` moves along at ``t`` [s],
        or None (default: the equilibrium is held, or is the measured posture). The rendered
        damping acts on the joints' rate relative to it (:mod:`exo_vsa.sim.impedance`), so
        that a task tracking a moving equilibrium is not dragged by its own damping."""
        return None

    def external_wrench(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray | None:
        """A wrench applied to the hand by the environment [N, N·m] (6,), world-aligned, or
        None (default)."""
        return None

    def metrics(self, log: Any) -> dict[str, Any]:
        """Task-specific metrics added to ``metrics.json`` (default none)."""
        return {}
