"""Assist-as-needed reaching: the hand stiffness grows with the patient's error, decays when
they perform (Emken et al. 2007)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin

from exo_vsa.allocation import ImpedanceTarget
from exo_vsa.exceptions import ParameterError
from exo_vsa.patients import PatientModel
from exo_vsa.tasks.reference_task import ReferenceTask, TargetCache, supported_posture
from exo_vsa.tasks.trajectory import waypoint_reference
from exo_vsa.validation import scalar


@dataclass(frozen=True)
class AssistAsNeededParams:
    """The error-based stiffness adaptation with forgetting (Emken, Benitez, Sideris, Bobrow &
    Reinkensmeyer, "Motor adaptation as a greedy optimization of error and effort",
    J. Neurophysiol. 97, 2007; Emken et al., IEEE ICRA 2005: ``K_{i+1} = f K_i + g e_i`` from one
    movement ``i`` to the next), applied continuously at the allocator rate with the movement
    time T as the trial length: ``K <- f^(dt/T) K + g (dt/T) |e|``, so a persistent error e
    drives K to ``g e / (-ln f)`` and a zero error lets it decay as ``f^(t/T)``.

    Attributes:
        forgetting: f per movement [-], in (0, 1). Default 0.8 (Emken et al. 2007 fitted
            f = 0.7-0.9 for human adaptation and used a robot forgetting factor below 1 so
            assistance fades when the patient performs).
        gain: g [N/m per m of hand error, per movement]. Default 20000: a persistent 1 cm error
            settles at ~900 N/m.
        movement_time: Trial length T [s]. Default 1.6 s (one reach plus hold).
        stiffness_min: Floor [N/m]. Default 50.
        stiffness_max: Ceiling [N/m]. Default 1500 (stiff haptic guidance in reaching robots
            is 500-2000 N/m; MIT-Manus ~ 200-2000 N/m, Krebs et al. 2003).
        stiffness_initial: K at t = 0 [N/m]. Default 200.
    """

    forgetting: float = 0.8
    gain: float = 20000.0
    movement_time: float = 1.6
    stiffness_min: float = 50.0
    stiffness_max: float = 1500.0
    stiffness_initial: float = 200.0

    def __post_init__(self) -> None:
        if not (0.0 < self.forgetting < 1.0):
            raise ParameterError("forgetting", self.forgetting, "a value in (0, 1)")
        scalar("gain", self.gain, 0.0)
        if not (np.isfinite(self.movement_time) and self.movement_time > 0.0):
            raise ParameterError("movement_time", self.movement_time, "> 0 [s]")
        scalar("stiffness_min", self.stiffness_min, 0.0)
        scalar("stiffness_max", self.stiffness_max, self.stiffness_min)
        scalar("stiffness_initial", self.stiffness_initial, self.stiffness_min, self.stiffness_max)


class AssistAsNeeded:
    """The adaptive stiffness state (pure update rule; the task calls :meth:`update`).

    Args:
        params: The rule's constants.
    """

    def __init__(self, params: AssistAsNeededParams | None = None) -> None:
        self.params = params or AssistAsNeededParams()
        self.stiffness = self.params.stiffness_initial
        self._log_f = math.log(self.params.forgetting)

    def update(self, error: float, elapsed: float) -> float:
        """Advance by ``elapsed`` [s] with hand error ``error`` [m]; return K [N/m] (bounded)."""
        p = self.params
        fraction = elapsed / p.movement_time
        value = math.exp(self._log_f * fraction) * self.stiffness + p.gain * fraction * error
        self.stiffness = min(max(value, p.stiffness_min), p.stiffness_max)
        return self.stiffness


@dataclass(frozen=True)
class ReachingParams:
    """The reaching exercise.

    Attributes:
        offsets: Hand targets relative to the start hand position [m], one per row: forward,
            medial (across the body), up. Default 10 cm each (center-out reaching as in
            MIT-Manus therapy, Krebs et al. 1998, targets 14 cm out; scaled to the exo's
            shorter workspace).
        move_time: Each reach or return [s]. Default 1.2 s (0.1 m in 1.2 s: stroke patients'
            reaching speeds, Levin 1996).
        hold_time: Rest at each target and at the centre [s]. Default 0.4 s.
        arm_support: Fraction of the arm's weight the exo carries [-]. Default 0.5
            (partial weight support, as in arm-weight-support reaching therapy, Prange et al.
            2009).
    """

    offsets: tuple[tuple[float, float, float], ...] = (
        (0.10, 0.0, 0.0),
        (0.0, 0.10, 0.0),
        (0.0, 0.0, 0.10),
    )
    move_time: float = 1.2
    hold_time: float = 0.4
    arm_support: float = 0.5

    def __post_init__(self) -> None:
        scalar("arm_support", self.arm_support, 0.0, 1.0)
        scalar("move_time", self.move_time, 1e-3)
        scalar("hold_time", self.hold_time, 0.0)
        shape = np.shape(self.offsets)
        if len(shape) != 2 or shape[0] < 1 or shape[1] != 3:
            raise ParameterError("offsets", self.offsets, "one or more (x, y, z) offsets [m]")


class AssistReachingTask(ReferenceTask):
    """Center-out minimum-jerk hand reaches; hand stiffness adapts to the patient's error.

    Target: isotropic ``K I`` at the hand [N/m] with K from :class:`AssistAsNeeded` (the
    allocator over-stiffens the direction along the shoulder-to-hand line, its documented
    limitation; the other two follow K), and the feed-forward as ``joint_torque``. Rebuilt when
    K moves 2 % or the torque 0.25 N·m. Command: ``q_eq`` the IK joint reference (so the
    allocated joint springs render ``J^T K J (q_ref - q)``, the hand spring), ``tau_ff`` the
    exo's gravity plus ``arm_support`` of the arm's, at the reference (precomputed).

    Args:
        impairment: The default patient's impairment [0, 1]. Default 0.5. (On an arm without
            a patient's arm, e.g. a UR5: no patient, and ``arm_support`` has no arm to carry.)
        params: The exercise; aan: the adaptation rule.
    """

    name: ClassVar[str] = "assist-reaching"
    summary: ClassVar[str] = "center-out reaches, hand stiffness grows with error (Emken 2007)"
    default_duration: ClassVar[float] = 10.0

    def __init__(
        self,
        impairment: float = 0.5,
        params: ReachingParams | None = None,
        aan: AssistAsNeededParams | None = None,
    ) -> None:
        self.impairment = scalar("impairment", impairment, 0.0, 1.0)
        self.params = params or ReachingParams()
        self.aan_params = aan or AssistAsNeededParams()

    def setup(self, exo: Any, duration: float, dt: float) -> np.ndarray:
        self.prepare(exo, duration, dt)
        p = self.params
        # the exo's neutral; another arm's start where its actuators can hold its weight
        q_start = exo.neutral() if exo.is_exoskeleton else supported_posture(exo)
        centre = exo.hand_position(q_start)
        points = [centre]
        for offset in p.offsets:
            points += [centre + np.asarray(offset), centre]
        hand = waypoint_reference(points, p.move_time, p.hold_time, duration, dt)
        self.hand_path_reference(hand, q_start)
        self.feedforward = self.gravity_models.along(self.joint_ref.position, p.arm_support)
        self.aan = AssistAsNeeded(self.aan_params)
        self.stiffness_history: list[tuple[float, float]] = []
        self._last_t: float | None = None
        self._cache = TargetCache()
        self._data = exo.model.createData()
        return self.joint_ref.position[0].copy()

    def patient(self) -> PatientModel:
        return self.default_patient(self.impairment)

    def command(self, t: float, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        i = self.index(t)
        return self.joint_ref.position[i], self.feedforward[i]

    def equilibrium_rate(self, t: float) -> np.ndarray:
        """The reference's rate [rad/s]: the equilibrium is the reference."""
        return self.joint_ref.velocity[self.index(t)]  # type: ignore[no-any-return]

    def hand_error(self, t: float, q: np.ndarray) -> float:
        """Distance of the hand from its reference [m] (Pinocchio forward kinematics)."""
        pin.forwardKinematics(self.exo.model, self._data, q)
        hand = pin.updateFramePlacement(self.exo.model, self._data, self.exo.hand_frame_id)
        hand_ref: np.ndarray = self.hand_ref  # type: ignore[assignment]  # set in setup
        return math.dist(hand.translation.tolist(), hand_ref[self.index(t)].tolist())

    def target(self, t: float, q: np.ndarray, v: np.ndarray) -> ImpedanceTarget:
        elapsed = 0.0 if self._last_t is None else max(t - self._last_t, 0.0)
        self._last_t = t
        stiffness = self.aan.update(self.hand_error(t, q), elapsed)
        self.stiffness_history.append((t, stiffness))
        torque = self.feedforward[self.index(t)]
        return self._cache.get(
            torque,
            stiffness,
            None,
            lambda: ImpedanceTarget(
                cartesian_stiffness=stiffness * np.eye(3), joint_torque=torque.copy()
            ),
        )

    def metrics(self, log: Any) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if self.stiffness_history:
            values = np.array([k for _, k in self.stiffness_history])
            out["aan_stiffness_final_N_per_m"] = float(values[-1])
            out["aan_stiffness_mean_N_per_m"] = float(values.mean())
            out["aan_stiffness_max_N_per_m"] = float(values.max())
        return out  # work and assistance ratio: the simulator's common metrics
