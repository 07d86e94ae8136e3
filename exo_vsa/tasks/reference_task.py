"""Shared machinery of the tasks that follow a precomputed reference.

:class:`ReferenceTask` holds a joint reference (and optionally a hand reference) sampled at
the control period, answers :meth:`reference` and :meth:`intent` (what the voluntary patient
model tries to follow) by indexing, and caches impedance targets so the allocator sees the
same object while the target does not change.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from exo_vsa.allocation import ImpedanceTarget
from exo_vsa.exceptions import ParameterError
from exo_vsa.tasks.gravity import GravityModels
from exo_vsa.tasks.ik import hand_path_ik
from exo_vsa.tasks.task import Task
from exo_vsa.tasks.trajectory import SampledReference, waypoint_reference


def finite_rows(name: str, array: np.ndarray) -> None:
    """Raise if a precomputed reference holds NaN/inf (an IK or setup bug, caught at setup)."""
    if not np.isfinite(array).all():
        raise ParameterError(name, "non-finite rows", "a finite reference")


class TargetCache:
    """Rebuild an :class:`ImpedanceTarget` only when its inputs moved by more than a tolerance.

    Args:
        torque_tolerance: Change in any joint torque that forces a rebuild [N·m].
        stiffness_tolerance: Relative change of the Cartesian stiffness scale that forces a
            rebuild [-].
    """

    def __init__(self, torque_tolerance: float = 0.25, stiffness_tolerance: float = 0.02) -> None:
        self.torque_tolerance = torque_tolerance
        self.stiffness_tolerance = stiffness_tolerance
        self.target: ImpedanceTarget | None = None
        self._torque: np.ndarray | None = None
        self._scale = -1.0
        self._key: object = None
        self.rebuilds = 0

    def get(self, torque: np.ndarray, scale: float, key: object, build: Any) -> ImpedanceTarget:
        """The cached target, or ``build()`` when ``torque`` [N·m], ``scale`` or ``key``
        changed."""
        if (
            self.target is None
            or key != self._key
            or abs(scale - self._scale) > self.stiffness_tolerance * max(abs(self._scale), 1e-9)
            or float(np.max(np.abs(torque - self._torque))) > self.torque_tolerance  # type: ignore[operator]
        ):
            self.target = build()
            self._torque = np.array(torque, dtype=float)
            self._scale = scale
            self._key = key
            self.rebuilds += 1
        return self.target


class ReferenceTask(Task):
    """A task with a joint reference ``self.joint_ref`` (and hand reference ``self.hand_ref``
    (N, 3) [m] or None) set by the subclass's :meth:`setup`."""

    joint_ref: SampledReference
    hand_ref: np.ndarray | None = None

    def _prepare(self, exo: Any, duration: float, dt: float) -> None:
        self.exo = exo
        self.duration = duration
        self.dt = dt
        self.gravity_models = GravityModels(exo)
        self.n = len(exo.joint_names)

    def _i(self, t: float) -> int:
        return self.joint_ref.index(t)

    def reference(self, t: float) -> tuple[np.ndarray | None, np.ndarray | None]:
        i = self._i(t)
        hand = None if self.hand_ref is None else self.hand_ref[i]
        return self.joint_ref.position[i], hand

    def intent(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """What the voluntary patient tries to follow: ``(q_ref [rad], v_ref [rad/s])``."""
        i = self._i(t)
        return self.joint_ref.position[i], self.joint_ref.velocity[i]

    def hand_of(self, q_path: np.ndarray) -> np.ndarray:
        """Hand positions (N, 3) [m] of joint configurations (N, nq) (Pinocchio FK, setup only)."""
        model, data, frame = self.exo.model, self.exo.model.createData(), self.exo.hand_frame_id
        out = np.empty((q_path.shape[0], 3))
        for i, q in enumerate(q_path):
            pin.forwardKinematics(model, data, q)
            out[i] = pin.updateFramePlacement(model, data, frame).translation
        return out

    def stroke_reference(self, params: Any, duration: float, dt: float) -> None:
        """Set ``joint_ref`` (minimum-jerk start -> end -> start strokes, repeated, from
        ``params.start``, ``params.end``, ``params.move_time``, ``params.hold_time``) and its
        ``hand_ref``."""
        start = self.check_posture("start", params.start)
        end = self.check_posture("end", params.end)
        self.joint_ref = waypoint_reference(
            [start, end, start], params.move_time, params.hold_time, duration, dt
        )
        self.hand_ref = self.hand_of(self.joint_ref.position)

    def check_posture(self, name: str, posture: tuple[float, ...]) -> np.ndarray:
        """A default posture as an array, refused (ParameterError) if it does not have one
        entry per actuated joint or lies outside the joint limits."""
        array = np.array(posture, dtype=float)
        if array.shape != (self.n,):
            raise ParameterError(name, posture, f"{self.n} joint angles [rad]")
        if np.any(array < self.exo.lower) or np.any(array > self.exo.upper):
            raise ParameterError(name, posture, "inside the joint limits [rad]")
        return array

    def hand_path_reference(self, hand: SampledReference, q_start: np.ndarray) -> None:
        """Set ``joint_ref`` and ``hand_ref`` from a hand reference by IK of every row
        (warm-started; velocities and accelerations by central differences)."""
        q = hand_path_ik(self.exo, hand.position, q_start)
        v = np.gradient(q, hand.dt, axis=0)
        a = np.gradient(v, hand.dt, axis=0)
        finite_rows("joint reference", q)
        self.joint_ref = SampledReference(hand.dt, q, v, a)
        self.hand_ref = hand.position
