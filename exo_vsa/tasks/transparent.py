"""Transparent mode: the exoskeleton carries itself with the softest springs that can."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from exo_vsa.allocation import ImpedanceTarget
from exo_vsa.exceptions import ParameterError
from exo_vsa.patients import PatientModel
from exo_vsa.tasks.reference_task import ReferenceTask, TargetCache
from exo_vsa.validation import scalar


@dataclass(frozen=True)
class TransparentParams:
    """The free motion the patient makes.

    Attributes:
        start: Start posture [rad], one angle per actuated joint. Default None: (20, 20, 0, 60)
            deg on the exoskeleton; ``exo.neutral()`` on another arm.
        end: Far posture [rad]. Default None: (20, 70, 0, 110) deg on the exoskeleton; on
            another arm :meth:`ReferenceTask.default_posture`.
        move_time: Each stroke [s]. Default 2.0 s. hold_time: rest at each end [s], 0.5 s.
        joint_stiffness: None (default): transparent, the allocator softens every joint as
            far as the torque allows, down to ``minimum_stiffness``. A value [N·m/rad]: the
            same rendering through springs that stiff, the comparison case ("the same motion
            at high stiffness").
        minimum_stiffness: Stiffness floor of the transparent mode [N·m/rad]. Default 5: the
            pivot cannot stiffen faster than 73 mm/s, so a joint at the very softest end
            (0.05 N·m/rad) meets a sudden torque with its deflection stop (a hard impact,
            measured: 400 stop ticks and 2.2 N·m interaction peaks in 8 s); at 5 N·m/rad the
            30 deg travel holds 2.6 N·m of unplanned torque while the pivot catches up.
    """

    start: tuple[float, ...] | None = None
    end: tuple[float, ...] | None = None
    move_time: float = 2.0
    hold_time: float = 0.5
    joint_stiffness: float | None = None
    minimum_stiffness: float = 5.0

    def __post_init__(self) -> None:
        scalar("minimum_stiffness", self.minimum_stiffness, 1e-6)
        scalar("move_time", self.move_time, 1e-3)
        scalar("hold_time", self.hold_time, 0.0)
        if self.joint_stiffness is not None and not (
            np.isfinite(self.joint_stiffness) and self.joint_stiffness > 0.0
        ):
            raise ParameterError("joint_stiffness", self.joint_stiffness, "None or > 0 [N·m/rad]")


class TransparentTask(ReferenceTask):
    """The exo renders its own gravity and velocity terms, nothing else.

    Command: ``q_eq = q`` (the measured posture: the springs never pull toward a reference),
    ``tau_ff = g_exo(q) + C_exo(q, v) v``: the combined model's ``rnea(q, v, 0)`` minus the
    arm-alone model's (Pinocchio), at the measured state. Target: ``K_d = 0`` and
    ``joint_torque = tau_ff`` (rebuilt on a 0.25 N·m change) so the allocator picks the
    softest stiffness whose envelope still delivers the torque.

    What keeps the interaction torque small: (1) the exo's weight and velocity terms are
    cancelled by feed-forward, so the arm does not carry them; (2) ``q_eq = q`` removes any
    restoring spring toward a reference; (3) with soft springs an error in the motor position
    (cascade-PI lag, encoder quantisation) maps to a small torque error ``k * e``. What remains:
    the exo's own inertia ``M_exo(q) a`` (not compensated: it needs an acceleration estimate,
    and positive acceleration feedback destabilises), the lag of the spring torque loop, and
    model error. The patient (voluntary, impairment 0) moves along the reference and supports
    their own arm.

    Args:
        impairment: Default patient's impairment [0, 1]. Default 0. (On an arm without a
            patient's arm, e.g. a UR5: no patient.)
        params: The motion.
    """

    name: ClassVar[str] = "transparent"
    summary: ClassVar[str] = "exo carries itself with the softest springs; patient moves freely"
    default_duration: ClassVar[float] = 8.0
    EXO_POSTURES: ClassVar[dict[str, tuple[float, ...]]] = {
        "start": (0.349066, 0.349066, 0.0, 1.047198),
        "end": (0.349066, 1.221730, 0.0, 1.919862),
    }

    def __init__(self, impairment: float = 0.0, params: TransparentParams | None = None) -> None:
        self.impairment = scalar("impairment", impairment, 0.0, 1.0)
        self.params = params or TransparentParams()

    def setup(self, exo: Any, duration: float, dt: float) -> np.ndarray:
        self.prepare(exo, duration, dt)
        p = self.params
        self.stroke_reference(p, duration, dt)
        self._q_eq = np.zeros(self.n)
        self._tau = np.zeros(self.n)
        floor = p.minimum_stiffness if p.joint_stiffness is None else p.joint_stiffness
        self._stiffness = np.full(self.n, float(floor))
        self._cache = TargetCache()
        return self.joint_ref.position[0].copy()

    def patient(self) -> PatientModel:
        return self.default_patient(self.impairment)

    def command(self, t: float, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self._q_eq[:] = q
        self._tau[:] = self.gravity_models.exo_only(q, v)
        return self._q_eq, self._tau

    def target(self, t: float, q: np.ndarray, v: np.ndarray) -> ImpedanceTarget:
        torque = self.gravity_models.exo_only(q, v).copy()
        stiffness = self._stiffness
        return self._cache.get(
            torque,
            0.0,
            None,
            lambda: ImpedanceTarget(
                joint_torque=torque,
                joint_stiffness=stiffness,
                damping_ratio=0.0,  # transparent: no rendered damping resists the patient
            ),
        )
