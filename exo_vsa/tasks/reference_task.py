"""Shared machinery of the tasks that follow a precomputed reference.

:class:`ReferenceTask` holds a joint reference (and optionally a hand reference) sampled at
the control period, answers :meth:`reference` and :meth:`intent` (what the voluntary patient
model tries to follow) by indexing, and caches impedance targets so the allocator sees the
same object while the target does not change.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import pinocchio as pin

from exo_vsa.allocation import ImpedanceTarget
from exo_vsa.exceptions import ParameterError
from exo_vsa.patients import CompositePatient, NoPatient, PatientModel, RelaxedArm, VoluntaryEffort
from exo_vsa.tasks.ik import hand_path_ik
from exo_vsa.tasks.task import Task
from exo_vsa.tasks.trajectory import SampledReference, waypoint_reference


def finite_rows(name: str, array: np.ndarray) -> None:
    """Raise if a precomputed reference holds NaN/inf (an IK or setup bug, caught at setup)."""
    if not np.isfinite(array).all():
        raise ParameterError(name, "non-finite rows", "a finite reference")


def supported_posture(exo: Any, samples: int = 256) -> np.ndarray:
    """A start posture [rad] for an arm other than the exoskeleton: ``exo.neutral()`` if its
    gravity torque is within a third of every actuator's nominal torque, else the posture of
    ``samples`` seeded ones (inside the limits, within +-pi, hand Jacobian well conditioned)
    whose largest gravity torque relative to the nominal torque is smallest.

    A UR5 at its neutral (stretched out) needs 59 N·m at the shoulder, more than a DSO-VSA's
    55.7 N·m: a task started there spends its run on the hard stops.
    """
    nominal = np.array([p.nominal_torque for p in exo.actuator_params])
    v_idx = list(exo.v_indices)

    def load(q: np.ndarray) -> float:
        return float(np.max(np.abs(exo.gravity(q)[v_idx]) / nominal))

    neutral = np.asarray(exo.neutral(), dtype=float)
    if load(neutral) <= 1.0 / 3.0:
        return neutral
    lower = np.maximum(np.asarray(exo.lower), -np.pi)
    upper = np.minimum(np.asarray(exo.upper), np.pi)
    rng = np.random.default_rng(0)  # seeded: the same posture every run
    best, best_load = neutral, load(neutral)
    q = neutral.copy()
    for _ in range(samples):
        q[list(exo.q_indices)] = lower + (upper - lower) * rng.random(lower.shape)
        sigma = np.linalg.svd(exo.hand_jacobian(q), compute_uv=False)[-1]
        value = load(q)
        if sigma > 0.1 and value < best_load:
            best, best_load = q.copy(), value
    return best


def stroke_end(exo: Any, start: np.ndarray, offset: float) -> np.ndarray:
    """``start`` with each actuated joint moved by ``offset`` [rad] (at most a quarter of its
    range) in the direction of the smaller gravity torque, clipped inside the limits."""
    lower, upper = np.asarray(exo.lower), np.asarray(exo.upper)
    q_idx, v_idx = list(exo.q_indices), list(exo.v_indices)
    span = np.minimum(0.25 * (upper - lower), offset)
    end = start.copy()
    for j, (qi, vi) in enumerate(zip(q_idx, v_idx, strict=True)):
        trials = []
        for sign in (1.0, -1.0):
            q = end.copy()
            q[qi] = np.clip(start[qi] + sign * span[j], lower[j], upper[j])
            trials.append((abs(float(exo.gravity(q)[vi])), q[qi]))
        end[qi] = min(trials)[1]
    return end


def _largest_change(new: Any, old: Any) -> float:
    """``max |new - old|`` of two short vectors, as Python floats (cheaper than numpy's
    reductions on four entries); NaN if either holds one, as ``np.max`` gives."""
    new, old = np.asarray(new, float), np.asarray(old, float)
    if new.ndim != 1 or new.shape != old.shape:  # broadcasting, as numpy does it
        return float(np.max(np.abs(new - old)))
    largest = 0.0
    for a, b in zip(new.tolist(), old.tolist(), strict=True):
        change = abs(a - b)
        if change != change:
            return change
        if change > largest:
            largest = change
    return largest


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
            or _largest_change(torque, self._torque) > self.torque_tolerance
        ):
            self.target = build()
            self._torque = np.array(torque, dtype=float)
            self._scale = scale
            self._key = key
            self.rebuilds += 1
        return self.target


class ReferenceTask(Task):
    """A task with a joint reference ``self.joint_ref`` (and hand reference ``self.hand_ref``
    (N, 3) [m] or None) set by the subclass's :meth:`setup`.

    In :meth:`setup`: call :meth:`prepare`, then one of :meth:`stroke_reference` (joint-space
    strokes between postures) or :meth:`hand_path_reference` (a sampled hand path, by IK), or
    set ``joint_ref`` directly; then :meth:`index` maps a time to the reference row.
    """

    joint_ref: SampledReference
    hand_ref: np.ndarray | None = None

    def index(self, t: float) -> int:
        """Row of the reference at time ``t`` [s] (clamped to the last row past the end)."""
        return self.joint_ref.index(t)

    def reference(self, t: float) -> tuple[np.ndarray | None, np.ndarray | None]:
        i = self.index(t)
        hand = None if self.hand_ref is None else self.hand_ref[i]
        return self.joint_ref.position[i], hand

    def intent(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """What the voluntary patient tries to follow: ``(q_ref [rad], v_ref [rad/s])``."""
        i = self.index(t)
        return self.joint_ref.position[i], self.joint_ref.velocity[i]

    def default_patient(self, impairment: float | None) -> PatientModel:
        """The built-in tasks' patient: the relaxed arm, plus a voluntary effort along
        :meth:`intent` with ``impairment`` unless it is None; :class:`NoPatient` on an arm
        without a patient's arm (:attr:`wears_arm`)."""
        if not self.wears_arm:
            return NoPatient()
        if impairment is None:
            return RelaxedArm()
        return CompositePatient([RelaxedArm(), VoluntaryEffort(impairment, self.intent)])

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
        ``hand_ref``. A posture that is None is :meth:`default_posture`'s."""
        start = self.check_posture("start", params.start)
        end = self.check_posture("end", params.end)
        self.joint_ref = waypoint_reference(
            [start, end, start], params.move_time, params.hold_time, duration, dt
        )
        self.hand_ref = self.hand_of(self.joint_ref.position)

    def check_posture(self, name: str, posture: tuple[float, ...] | None) -> np.ndarray:
        """A posture as an array, refused (ParameterError) if it does not have one entry per
        actuated joint or lies outside the joint limits; None: :meth:`default_posture`."""
        if posture is None:
            return self.default_posture(name)
        array = np.array(posture, dtype=float)
        if array.shape != (self.n,):
            raise ParameterError(name, posture, f"{self.n} joint angles [rad]")
        if np.any(array < self.exo.lower) or np.any(array > self.exo.upper):
            raise ParameterError(name, posture, "inside the joint limits [rad]")
        return array

    def default_posture(self, name: str) -> np.ndarray:
        """The posture ``"start"`` or ``"end"`` of a stroke when the task's parameters leave it
        None: the task's exoskeleton default (``EXO_POSTURES``) on the exoskeleton; on another
        arm :func:`supported_posture` for the start and, for the end, each joint moved by
        ``END_OFFSET`` toward the side where gravity pulls less (inside the limits)."""
        if self.exo.is_exoskeleton and name in self.EXO_POSTURES:
            return np.array(self.EXO_POSTURES[name], dtype=float)
        start = supported_posture(self.exo)
        if name == "start":
            return start
        return stroke_end(self.exo, start, self.END_OFFSET)

    #: Joint travel of the default stroke on an arm other than the exoskeleton [rad].
    END_OFFSET: ClassVar[float] = 0.4
    #: Default stroke postures on the exoskeleton, ``"start"``/``"end"`` -> angles [rad].
    EXO_POSTURES: ClassVar[dict[str, tuple[float, ...]]] = {}

    def hand_path_reference(self, hand: SampledReference, q_start: np.ndarray) -> None:
        """Set ``joint_ref`` and ``hand_ref`` from a hand reference by IK of every row
        (warm-started; velocities and accelerations by central differences)."""
        q = hand_path_ik(self.exo, hand.position, q_start)
        v = np.gradient(q, hand.dt, axis=0)
        a = np.gradient(v, hand.dt, axis=0)
        finite_rows("joint reference", q)
        self.joint_ref = SampledReference(hand.dt, q, v, a)
        self.hand_ref = hand.position
