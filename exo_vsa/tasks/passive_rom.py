"""Passive range of motion: the exoskeleton moves the relaxed arm through a joint trajectory."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin

from exo_vsa.allocation import ImpedanceTarget
from exo_vsa.exceptions import ParameterError
from exo_vsa.patients import PatientModel
from exo_vsa.tasks.reference_task import ReferenceTask, TargetCache, finite_rows
from exo_vsa.validation import scalar


@dataclass(frozen=True)
class PassiveROMParams:
    """Passive range-of-motion exercise.

    Attributes:
        start: Start (and return) posture [rad], one angle per actuated joint. Default None:
            (20, 20, 0, 30) deg on the exoskeleton; ``exo.neutral()`` on another arm.
        end: Far posture [rad]. Default None: (20, 80, 0, 120) deg on the exoskeleton (on
            another arm, :meth:`ReferenceTask.default_posture`): shoulder flexion 20 -> 80 deg and
            elbow 30 -> 120 deg, inside the functional range of daily activities (Namdari et
            al., J. Shoulder Elbow Surg. 21, 2012) and 10 deg short of the flexion gimbal
            singularity at 90 deg.
        move_time: Each stroke [s]. Default 3 s (about 25 deg/s peak at the shoulder: CPM
            devices run 2-10 deg/s to 1-2 s strokes; slow enough to stay below the 30-60 deg/s
            spastic reflex thresholds, Levin & Feldman 1994).
        hold_time: Rest at each end [s]. Default 0.5 s.
        joint_stiffness: Joint stiffness asked of the allocator [N·m/rad], one value for
            every joint or one per joint. Default 3000 (~52 N·m/deg): a 1 N·m disturbance
            moves the joint 0.02 deg.
    """

    start: tuple[float, ...] | None = None
    end: tuple[float, ...] | None = None
    move_time: float = 3.0
    hold_time: float = 0.5
    joint_stiffness: float | tuple[float, ...] = 3000.0

    def __post_init__(self) -> None:
        scalar("move_time", self.move_time, 1e-3)
        scalar("hold_time", self.hold_time, 0.0)
        values = np.asarray(self.joint_stiffness, dtype=float)
        if values.ndim > 1 or not (np.isfinite(values).all() and (values > 0.0).all()):
            raise ParameterError(
                "joint_stiffness", self.joint_stiffness, "a value or one per joint, > 0 [N·m/rad]"
            )


class PassiveROMTask(ReferenceTask):
    """The exo drives a minimum-jerk joint trajectory at high joint stiffness.

    Target: ``joint_stiffness`` on every joint (no Cartesian term) with the feed-forward torque
    as ``joint_torque`` so the allocator keeps it inside the envelope. Command: ``q_eq`` the
    reference, ``tau_ff`` the inverse dynamics of exo + arm along the reference
    (``pin.rnea(q_ref, v_ref, a_ref)``, precomputed at setup: gravity compensation plus the
    reference's inertial and velocity terms); the stiff spring corrects the rest, including
    the relaxed arm's passive moments.

    Args:
        impairment: None (default): the patient is the relaxed arm only. A value in [0, 1]:
            the relaxed arm plus a voluntary effort along the same reference with that
            impairment. (On an arm without a patient's arm, e.g. a UR5: no patient.)
        params: The exercise (defaults above).
    """

    name: ClassVar[str] = "passive-rom"
    summary: ClassVar[str] = "exo moves the relaxed arm through a min-jerk joint trajectory, stiff"
    default_duration: ClassVar[float] = 8.0
    EXO_POSTURES: ClassVar[dict[str, tuple[float, ...]]] = {
        "start": (0.349066, 0.349066, 0.0, 0.523599),
        "end": (0.349066, 1.396263, 0.0, 2.094395),
    }

    def __init__(
        self, impairment: float | None = None, params: PassiveROMParams | None = None
    ) -> None:
        self.impairment = None if impairment is None else scalar("impairment", impairment, 0.0, 1.0)
        self.params = params or PassiveROMParams()

    def setup(self, exo: Any, duration: float, dt: float) -> np.ndarray:
        self.prepare(exo, duration, dt)
        p = self.params
        self.stroke_reference(p, duration, dt)
        model, data = exo.model, exo.model.createData()
        ref = self.joint_ref
        self.feedforward = np.array(
            [
                pin.rnea(model, data, q, v, a)
                for q, v, a in zip(ref.position, ref.velocity, ref.acceleration, strict=True)
            ]
        )
        finite_rows("feedforward", self.feedforward)
        stiffness = np.asarray(p.joint_stiffness, dtype=float)
        if stiffness.ndim == 1 and stiffness.shape != (self.n,):
            raise ParameterError(
                "joint_stiffness", p.joint_stiffness, f"a value or {self.n} values [N·m/rad]"
            )
        self._stiffness = np.broadcast_to(stiffness, (self.n,)).copy()
        self._cache = TargetCache()
        return ref.position[0].copy()

    def patient(self) -> PatientModel:
        # impairment given: a patient who also takes part in the motion
        return self.default_patient(self.impairment)

    def command(self, t: float, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        i = self.index(t)
        return self.joint_ref.position[i], self.feedforward[i]

    def equilibrium_rate(self, t: float) -> np.ndarray:
        """The reference's rate [rad/s]: the equilibrium is the reference."""
        return self.joint_ref.velocity[self.index(t)]  # type: ignore[no-any-return]

    def target(self, t: float, q: np.ndarray, v: np.ndarray) -> ImpedanceTarget:
        torque = self.feedforward[self.index(t)]
        return self._cache.get(
            torque,
            0.0,
            None,
            lambda: ImpedanceTarget(
                joint_torque=torque, joint_stiffness=self._stiffness, cartesian_weight=0.0
            ),
        )

    def metrics(self, log: Any) -> dict[str, Any]:
        q = getattr(log, "q", None)
        if q is None or len(q) == 0:
            return {}
        q = np.asarray(q)
        reference = self.joint_ref.position
        return {
            "rom_achieved_deg": np.degrees(q.max(axis=0) - q.min(axis=0)).tolist(),
            "rom_reference_deg": np.degrees(reference.max(axis=0) - reference.min(axis=0)).tolist(),
        }
