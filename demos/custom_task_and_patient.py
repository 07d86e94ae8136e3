"""A custom task (an 8 cm hand circle with a fading stiffness) and a custom patient (a tremor),
public names only."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from exo_vsa.allocation import ImpedanceTarget
from exo_vsa.patients import PatientModel, RelaxedArm
from exo_vsa.robot import load_exoskeleton
from exo_vsa.sim import simulate
from exo_vsa.tasks import ReferenceTask, SampledReference, TargetCache

OUT = Path("out/demos/custom")


class FadingCircleTask(ReferenceTask):
    """The hand traces a circle in the frontal plane; the hand stiffness fades from
    ``stiffness_start`` to ``stiffness_end`` [N/m] with time constant ``fade_time`` [s], so the
    patient is guided at first and then left to do the work.

    Args:
        diameter: Circle diameter [m].
        period: One turn [s].
        stiffness_start: Hand stiffness at t = 0 [N/m].
        stiffness_end: Hand stiffness it fades to [N/m].
        fade_time: Time constant of the fade [s].
    """

    name = "fading-circle"
    summary = "8 cm hand circle, the guiding stiffness fades"
    default_duration = 6.0

    def __init__(
        self,
        diameter: float = 0.08,
        period: float = 3.0,
        stiffness_start: float = 800.0,
        stiffness_end: float = 100.0,
        fade_time: float = 2.0,
    ) -> None:
        self.diameter, self.period = diameter, period  # [m], [s]
        self.stiffness_start, self.stiffness_end = stiffness_start, stiffness_end  # [N/m]
        self.fade_time = fade_time  # [s]

    def setup(self, exo: Any, duration: float, dt: float) -> np.ndarray:
        self.prepare(exo, duration, dt)  # exo, duration, dt, n, gravity_models
        q_start = exo.neutral()
        centre = exo.hand_position(q_start)
        t = np.arange(int(round(duration / dt)) + 1) * dt
        phase = 2.0 * math.pi * t / self.period
        radius = self.diameter / 2.0
        # the circle starts at the hand: y, z offsets of a circle through the start point
        offset = np.stack([0.0 * t, radius * np.sin(phase), radius * (1.0 - np.cos(phase))], 1)
        rate = 2.0 * math.pi / self.period
        velocity = np.stack(
            [0.0 * t, radius * rate * np.cos(phase), radius * rate * np.sin(phase)], 1
        )
        acceleration = np.gradient(velocity, dt, axis=0)
        self.hand_path_reference(
            SampledReference(dt, centre + offset, velocity, acceleration), q_start
        )
        # exo weight plus the whole arm weight: the springs only guide along the circle
        self.feedforward = self.gravity_models.along(self.joint_ref.position, 1.0)  # [N·m]
        self.cache = TargetCache()
        return self.joint_ref.position[0].copy()

    def stiffness(self, t: float) -> float:
        """The fading hand stiffness [N/m] at ``t`` [s]."""
        fade = math.exp(-t / self.fade_time)
        return self.stiffness_end + (self.stiffness_start - self.stiffness_end) * fade

    def command(self, t: float, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        i = self.index(t)
        return self.joint_ref.position[i], self.feedforward[i]

    def target(self, t: float, q: np.ndarray, v: np.ndarray) -> ImpedanceTarget:
        torque, stiffness = self.feedforward[self.index(t)], self.stiffness(t)
        return self.cache.get(
            torque,
            stiffness,
            None,
            lambda: ImpedanceTarget(
                cartesian_stiffness=stiffness * np.eye(3), joint_torque=torque.copy()
            ),
        )

    def metrics(self, log: Any) -> dict[str, Any]:
        error = np.linalg.norm(np.asarray(log.hand) - np.asarray(log.hand_ref), axis=1)
        return {"circle_error_rms_m": float(np.sqrt(np.nanmean(error**2)))}


class Tremor(PatientModel):
    """A sinusoidal elbow tremor on top of another patient model.

    Args:
        amplitude: Elbow torque amplitude [N·m].
        frequency: Tremor frequency [Hz] (parkinsonian rest tremor: 4-6 Hz).
        joint: Index of the joint it acts on (default the last: the elbow).
    """

    name = "tremor"

    def __init__(self, amplitude: float = 1.0, frequency: float = 5.0, joint: int = -1) -> None:
        self.amplitude, self.frequency, self.joint = amplitude, frequency, joint

    def reset(self, exo: Any) -> None:
        super().reset(exo)  # n_joints and a zeroed torque_buffer
        self.omega = 2.0 * math.pi * self.frequency  # [rad/s]

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        self.torque_buffer[self.joint] = self.amplitude * math.sin(self.omega * t)
        return self.torque_buffer


def main(duration: float = 6.0, out: Path = OUT) -> dict[str, Any]:
    """Run the circle with the task's patient (none) plus the tremor; return the metrics."""
    exo = load_exoskeleton()
    task = FadingCircleTask()
    # a relaxed arm from the built-in models plus the custom tremor: their torques add
    patient = RelaxedArm().plus(Tremor(amplitude=1.0, frequency=5.0))  # [N·m], [Hz]
    log = simulate(exo, task, duration, patient=patient, out_dir=out)
    m = log.metrics
    print(
        f"circle error RMS {1e3 * m['circle_error_rms_m']:.1f} mm, "
        f"interaction torque peak {m['interaction_torque_peak_Nm']:.2f} N·m; wrote {out}/"
    )
    return m


if __name__ == "__main__":
    main()
