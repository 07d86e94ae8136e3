"""Resistive training: the exoskeleton renders a spring-damper the patient works against."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from exo_vsa.actuator import vsm
from exo_vsa.allocation import ImpedanceTarget
from exo_vsa.patients import PatientModel
from exo_vsa.tasks.reference_task import ReferenceTask, TargetCache
from exo_vsa.validation import check_joint_count, per_joint, scalar


@dataclass(frozen=True)
class ResistiveParams:
    """The resistance and the patient's exercise.

    Attributes:
        stiffness: Virtual spring toward the start posture [N·m/rad], per joint. Default
            (0, 3, 0, 4): an elastic band of 3-4 N·m/rad, 5-10 % of healthy strength over
            1 rad (Harbo et al. 2012), the light end of progressive resistance training after
            stroke (Ada, Dorsch & Canning, Aust. J. Physiother. 52, 2006). With the default
            voluntary gains the patient ends a stroke about 10 deg short at the elbow (the
            PD patient pushes in proportion to its error).
        damping: Viscous resistance [N·m·s/rad]. Default (0, 0.5, 0, 0.8): 0.5-0.8 N·m at
            1 rad/s (isokinetic-like resistance, chosen).
        start: Start posture and spring rest [rad]. Default (20, 20, 0, 40) deg.
        end: Far posture the patient moves to [rad]. Default (20, 60, 0, 110) deg.
        move_time: Each stroke [s]. Default 1.5 s. hold_time: rest at each end [s], 0.5 s.
        headroom: Stiffness floor factor [-]: each joint's spring is kept at least as stiff as
            its envelope needs to hold ``headroom`` times the peak torque of the exercise
            (resistance + exo terms along the reference) at the allocator's 80 % envelope use.
            Default 1.5. The pivot stiffens at most at 73 mm/s; without a floor the allocator
            softens a joint whenever the resistance passes through zero and the next stroke
            drives it into its deflection stop (measured: 1,650 stop ticks, 116 N·m peaks).
    """

    stiffness: tuple[float, ...] = (0.0, 3.0, 0.0, 4.0)
    damping: tuple[float, ...] = (0.0, 0.5, 0.0, 0.8)
    start: tuple[float, ...] = (0.349066, 0.349066, 0.0, 0.698132)
    end: tuple[float, ...] = (0.349066, 1.047198, 0.0, 1.919862)
    move_time: float = 1.5
    hold_time: float = 0.5
    headroom: float = 1.5
    _arrays: dict[str, np.ndarray] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        arrays = {
            "stiffness": per_joint("stiffness", self.stiffness),
            "damping": per_joint("damping", self.damping),
        }
        check_joint_count("damping", arrays["damping"], arrays["stiffness"].size)
        scalar("move_time", self.move_time, 1e-3)
        scalar("hold_time", self.hold_time, 0.0)
        scalar("headroom", self.headroom, 1.0)
        object.__setattr__(self, "_arrays", arrays)

    def array(self, name: str) -> np.ndarray:
        """A per-joint parameter as a float array (shared: do not modify)."""
        return self._arrays[name]


class ResistiveTask(ReferenceTask):
    """Rendered resistance ``tau_res = -K_r (q - q_start) - B_r v`` on top of the exo's own
    gravity and velocity terms (Pinocchio, measured ``q``, ``v``), all in the feed-forward:
    ``tau_ff = g_exo(q) + C_exo(q, v) v + tau_res``, ``q_eq = q`` (no physical spring
    restoring). Target: no Cartesian stiffness, ``joint_torque = tau_ff`` (rebuilt on a
    0.25 N·m change), so the allocator picks the softest springs that deliver the torque. The
    resistance is virtual (a torque), not the VSA's spring: the spring stays as soft as the
    torque allows, which keeps the rendering error small. The patient (voluntary, impairment
    0.1) strokes between ``start`` and ``end`` and supports their own arm.

    Args:
        impairment: Default patient's impairment [0, 1]. Default 0.1.
        params: Resistance and exercise.
    """

    name: ClassVar[str] = "resistive"
    summary: ClassVar[str] = "exo renders a spring-damper resistance the patient overcomes"
    default_duration: ClassVar[float] = 8.0
    needs_exoskeleton: ClassVar[str | None] = (
        "the resistance, its rest posture and the work done against it are per exoskeleton "
        "joint, and the exercise is the patient's own voluntary effort with a human arm"
    )

    def __init__(self, impairment: float = 0.1, params: ResistiveParams | None = None) -> None:
        self.impairment = scalar("impairment", impairment, 0.0, 1.0)
        self.params = params or ResistiveParams()

    def setup(self, exo: Any, duration: float, dt: float) -> np.ndarray:
        self.prepare(exo, duration, dt)
        p = self.params
        self._k = p.array("stiffness")
        self._b = p.array("damping")
        check_joint_count("stiffness", self._k, self.n)
        self._rest = np.array(p.start, dtype=float)
        check_joint_count("start", self._rest, self.n)
        self.stroke_reference(p, duration, dt)
        self._q_eq = np.zeros(self.n)
        self._tau = np.zeros(self.n)
        self._work = np.zeros(self.n)
        self._cache = TargetCache()
        self._floor = self._stiffness_floor(exo)
        return self.joint_ref.position[0].copy()

    def _stiffness_floor(self, exo: Any) -> np.ndarray:
        """Per-joint stiffness [N·m/rad] holding ``headroom`` x the exercise's peak torque."""
        ref = self.joint_ref
        work = np.empty(self.n)
        peak = np.zeros(self.n)
        for k in range(0, len(ref.position), 10):
            q, v = ref.position[k], ref.velocity[k]
            torque = self.resistance(q, v, work) + self.gravity_models.exo_only(q, v)
            np.maximum(peak, np.abs(torque), out=peak)
        floor = np.empty(self.n)
        for i, params in enumerate(exo.actuator_params):
            demand = min(self.params.headroom * peak[i] / 0.8, params.nominal_torque)
            floor[i] = max(float(vsm.stiffness_for_torque(params, demand)), 1.0)
        return floor

    def patient(self) -> PatientModel:
        return self.default_patient(self.impairment)

    def resistance(self, q: np.ndarray, v: np.ndarray, out: np.ndarray) -> np.ndarray:
        """``-K_r (q - q_start) - B_r v`` [N·m] written into ``out``."""
        np.subtract(self._rest, q, out=out)
        out *= self._k
        np.multiply(self._b, v, out=self._work)
        out -= self._work
        return out

    def command(self, t: float, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self._q_eq[:] = q
        tau = self.resistance(q, v, self._tau)
        tau += self.gravity_models.exo_only(q, v)
        return self._q_eq, tau

    def target(self, t: float, q: np.ndarray, v: np.ndarray) -> ImpedanceTarget:
        torque = self.resistance(q, v, np.empty(self.n)) + self.gravity_models.exo_only(q, v)
        return self._cache.get(
            torque,
            0.0,
            None,
            # the task renders its own spring-damper through the torque: no modal damping on top
            lambda: ImpedanceTarget(
                joint_torque=torque, joint_stiffness=self._floor, damping_ratio=0.0
            ),
        )

    def metrics(self, log: Any) -> dict[str, Any]:
        try:
            t, q, v = np.asarray(log.t), np.asarray(log.q), np.asarray(log.v)
        except AttributeError:
            return {}
        if t.size < 2:
            return {}
        resistance = -(q - self._rest) * self._k - v * self._b
        dt = np.diff(t, prepend=t[0])
        power = np.sum(resistance * v, axis=1)
        return {
            "work_against_resistance_J": float(-np.sum(power * dt)),
            "resistance_torque_rms_Nm": float(np.sqrt(np.mean(np.sum(resistance**2, axis=1)))),
        }
