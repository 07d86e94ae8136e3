"""The public extension points: a custom task and a custom patient through public names only."""

import math

import numpy as np
import pytest

from exo_vsa import ImpedanceTarget, PatientModel, Task, load_exoskeleton, simulate
from exo_vsa.exceptions import TaskArmError
from exo_vsa.patients import RelaxedArm
from exo_vsa.tasks import TASKS, ReferenceTask, SampledReference, TargetCache


class HoldWithFadingStiffness(ReferenceTask):
    """Hold the hand on a small circle while the hand stiffness fades (test task)."""

    name = "test-circle"
    summary = "test"

    def setup(self, exo, duration, dt):
        self.prepare(exo, duration, dt)
        q_start = exo.neutral()
        centre = exo.hand_position(q_start)
        t = np.arange(int(round(duration / dt)) + 1) * dt
        phase = 2.0 * math.pi * t / 2.0
        offset = 0.04 * np.stack([0.0 * t, np.sin(phase), 1.0 - np.cos(phase)], 1)
        velocity = np.gradient(offset, dt, axis=0)
        reference = SampledReference(
            dt, centre + offset, velocity, np.gradient(velocity, dt, axis=0)
        )
        self.hand_path_reference(reference, q_start)
        self.feedforward = self.gravity_models.along(self.joint_ref.position, 1.0)
        self.cache = TargetCache()
        self.stiffness_seen = []
        return self.joint_ref.position[0].copy()

    def command(self, t, q, v):
        i = self.index(t)
        return self.joint_ref.position[i], self.feedforward[i]

    def target(self, t, q, v):
        stiffness = 100.0 + 700.0 * math.exp(-t / 0.3)  # [N/m]
        self.stiffness_seen.append(stiffness)
        torque = self.feedforward[self.index(t)]
        return self.cache.get(
            torque,
            stiffness,
            None,
            lambda: ImpedanceTarget(cartesian_stiffness=stiffness * np.eye(3), joint_torque=torque),
        )

    def metrics(self, log):
        return {"custom_metric_m": 0.01}


class ConstantPush(PatientModel):
    """A constant elbow torque (test patient)."""

    name = "push"

    def reset(self, exo):
        super().reset(exo)
        self.torque_buffer[-1] = 0.5

    def torque(self, t, q, v):
        return self.torque_buffer


def test_custom_task_and_patient_run_through_the_public_api():
    """A subclass of ReferenceTask and one of PatientModel run and report their own metric."""
    exo = load_exoskeleton()
    task = HoldWithFadingStiffness()
    patient = RelaxedArm().plus(ConstantPush())
    log = simulate(exo, task, duration=0.6, patient=patient)
    assert log.error is None and len(log) == 600
    assert log.metrics["custom_metric_m"] == 0.01
    assert task.stiffness_seen[0] > task.stiffness_seen[-1]
    relaxed = RelaxedArm()
    relaxed.reset(exo)
    expected = relaxed.torque(0.0, log.arm_q[0], log.arm_v[0]).copy()  # it acts on the arm
    expected[-1] += 0.5  # the push adds to the relaxed arm's torques
    np.testing.assert_allclose(log.patient_torque[0], expected, atol=1e-9)
    hand_error = np.linalg.norm(log.hand - log.hand_ref, axis=1)
    # [m] guided by 100-800 N/m plus full weight support (measured 23 mm since the symmetric
    # match stopped over-stiffening one axis, issue 12; 20 mm before)
    assert np.nanmax(hand_error) < 0.03


def test_base_task_prepare_sets_the_public_attributes():
    """Task.prepare stores exo, duration, dt, n and gravity models; setup returns neutral."""

    class Still(Task):
        name = "still"

        def target(self, t, q, v):
            return ImpedanceTarget(joint_stiffness=np.full(self.n, 100.0))

        def command(self, t, q, v):
            return q[: self.n], np.zeros(self.n)

    exo = load_exoskeleton()
    task = Still()
    q0 = task.setup(exo, 1.0, 1e-3)
    np.testing.assert_array_equal(q0, exo.neutral())
    assert task.exo is exo and task.n == 4 and task.dt == 1e-3 and task.duration == 1.0
    assert task.gravity_models.combined(q0).shape == (4,)


def test_arm_specific_tasks_refuse_other_arms_with_a_typed_error():
    """haptic-tunnel and resistive name why they need the exoskeleton (an arm-less exo too)."""
    bare = load_exoskeleton(attach_arm=False)
    for name in ("haptic-tunnel", "resistive"):
        assert TASKS[name].needs_exoskeleton
        with pytest.raises(TaskArmError, match="needs the exoskeleton") as caught:
            TASKS[name]().setup(bare, 1.0, 1e-3)
        assert caught.value.task == name and caught.value.reason
