"""The five rehabilitation tasks: references, targets, commands, allocator acceptance."""

import math

import numpy as np
import pinocchio as pin
import pytest

from exo_vsa.allocation import ImpedanceAllocator, ImpedanceTarget
from exo_vsa.exceptions import ParameterError
from exo_vsa.patients import PatientModel
from exo_vsa.robot import load_exoskeleton
from exo_vsa.tasks import (
    TASKS,
    AssistAsNeeded,
    AssistAsNeededParams,
    HapticTunnelTask,
    PassiveROMTask,
    ResistiveTask,
    TransparentTask,
    tunnel_stiffness,
)

DURATION = 4.0  # [s]
DT = 1e-3  # [s]
TIMES = (0.0, 0.7, 1.9, 3.3, 10.0)  # [s], the last past the end


@pytest.fixture(scope="module")
def exo():
    return load_exoskeleton()


@pytest.fixture(scope="module")
def tasks(exo):
    built = {}
    for name, cls in TASKS.items():
        task = cls()
        q0 = task.setup(exo, DURATION, DT)
        built[name] = (task, q0)
    return built


def test_task_ids_are_the_contract():
    """TASKS holds exactly the five command-line ids, each class carrying its own id."""
    assert set(TASKS) == {
        "passive-rom",
        "assist-reaching",
        "haptic-tunnel",
        "resistive",
        "transparent",
    }
    assert all(cls.name == name and cls.summary for name, cls in TASKS.items())


def test_references_inside_joint_limits(exo, tasks):
    """Every precomputed joint reference and start posture lies inside the joint limits."""
    for task, q0 in tasks.values():
        ref = task.joint_ref.position
        assert np.isfinite(ref).all()
        assert np.all(ref >= exo.lower) and np.all(ref <= exo.upper)
        assert np.all(q0 >= exo.lower) and np.all(q0 <= exo.upper)
        assert len(task.joint_ref) == round(DURATION / DT) + 1


def test_targets_and_commands_valid_and_allocatable(exo, tasks):
    """target() is an ImpedanceTarget the real allocator solves; command() is finite (n,)."""
    for name, (task, _) in tasks.items():
        allocator = ImpedanceAllocator(exo)
        patient = task.patient()
        assert isinstance(patient, PatientModel)
        patient.reset(exo)
        for t in TIMES:
            q_ref, _ = task.reference(t)
            q = q_ref + 0.01
            v = np.full(4, 0.1)
            target = task.target(t, q, v)
            assert isinstance(target, ImpedanceTarget)
            target.check_size(4)
            allocation = allocator.solve(q, target)
            assert allocation.status == "solved" and not allocation.fallback, name
            q_eq, tau_ff = task.command(t, q, v)
            assert q_eq.shape == (4,) and tau_ff.shape == (4,), name
            assert np.isfinite(q_eq).all() and np.isfinite(tau_ff).all(), name
            assert np.isfinite(patient.torque(t, q, v)).all(), name


def test_target_object_reused_while_unchanged(exo, tasks):
    """A target whose inputs did not change is the same object (the allocator caches it)."""
    task, _ = tasks["passive-rom"]
    q = task.reference(0.1)[0]
    assert task.target(0.1, q, np.zeros(4)) is task.target(0.1, q, np.zeros(4))


def test_passive_rom_feedforward_is_inverse_dynamics(exo, tasks):
    """Passive ROM: q_eq is the reference and tau_ff Pinocchio's rnea along it."""
    task, _ = tasks["passive-rom"]
    data = exo.model.createData()
    for t in (0.5, 1.2, 2.0):
        i = task.joint_ref.index(t)
        q_eq, tau_ff = task.command(t, np.zeros(4), np.zeros(4))
        np.testing.assert_array_equal(q_eq, task.joint_ref.position[i])
        expected = pin.rnea(
            exo.model, data, q_eq, task.joint_ref.velocity[i], task.joint_ref.acceleration[i]
        )
        np.testing.assert_allclose(tau_ff, expected, rtol=1e-12, atol=1e-12)
    target = task.target(1.0, q_eq, np.zeros(4))
    np.testing.assert_array_equal(target.joint_stiffness, 3000.0)


def test_reaching_hand_reference_matches_joint_reference(exo, tasks):
    """The IK joint reference puts the hand on the min-jerk hand path to 1e-6 m."""
    task, _ = tasks["assist-reaching"]
    for i in range(0, len(task.joint_ref), 250):
        hand = exo.hand_position(task.joint_ref.position[i])
        assert np.linalg.norm(hand - task.hand_ref[i]) < 1e-6


def test_aan_grows_with_persistent_error_and_forgets_without():
    """K rises toward g e / (-ln f) under a constant error and decays as f^(t/T) at zero."""
    p = AssistAsNeededParams(stiffness_max=1e6, stiffness_min=1.0, stiffness_initial=100.0)
    rule = AssistAsNeeded(p)
    error = 0.01
    values = [rule.update(error, 0.005) for _ in range(30000)]
    assert all(b >= a for a, b in zip(values, values[1:], strict=False))
    assert values[100] > values[0]
    settle = p.gain * error / -math.log(p.forgetting)
    assert values[-1] == pytest.approx(settle, rel=0.01)
    start = rule.stiffness
    rule.update(0.0, p.movement_time)
    assert rule.stiffness == pytest.approx(p.forgetting * start, rel=1e-12)


def test_aan_stays_bounded():
    """K never leaves [K_min, K_max] however large or small the error."""
    p = AssistAsNeededParams()
    rule = AssistAsNeeded(p)
    assert max(rule.update(1.0, 0.005) for _ in range(500)) == p.stiffness_max
    assert min(rule.update(0.0, 0.005) for _ in range(20000)) == p.stiffness_min
    with pytest.raises(ParameterError, match="forgetting"):
        AssistAsNeededParams(forgetting=1.0)


def test_aan_task_stiffness_rises_with_error(exo):
    """In the task, a hand held off its path raises the Cartesian stiffness asked for."""
    task = TASKS["assist-reaching"]()
    task.setup(exo, 2.0, DT)
    q_off = task.joint_ref.position[0] + np.array([0.0, 0.1, 0.0, 0.1])
    first = task.target(0.0, q_off, np.zeros(4)).cartesian_stiffness[0, 0]
    for k in range(1, 200):
        target = task.target(k * 0.005, q_off, np.zeros(4))
    assert target.cartesian_stiffness[0, 0] > 2.0 * first


def test_tunnel_stiffness_eigenvectors():
    """K's eigenvectors are the tangent (eigenvalue k_along) and its normals (k_across)."""
    tangent = np.array([0.3, -0.8, 0.5])
    stiffness = tunnel_stiffness(tangent, 1000.0, 20.0)
    unit = tangent / np.linalg.norm(tangent)
    np.testing.assert_allclose(stiffness @ unit, 20.0 * unit, atol=1e-12)
    normal = np.cross(unit, [1.0, 0.0, 0.0])
    normal /= np.linalg.norm(normal)
    for n in (normal, np.cross(unit, normal)):
        np.testing.assert_allclose(stiffness @ n, 1000.0 * n, atol=1e-12)
    np.testing.assert_allclose(np.linalg.eigvalsh(stiffness), [20.0, 1000.0, 1000.0])
    with pytest.raises(ParameterError, match="tangent"):
        tunnel_stiffness(np.zeros(3), 1.0, 1.0)


def test_tunnel_equilibrium_is_the_hand_projection(exo, tasks):
    """q_eq puts the hand at the projection of the measured hand on the path (1 mm grid)."""
    task: HapticTunnelTask = tasks["haptic-tunnel"][0]
    target = task.target(0.0, task.q_path[0], np.zeros(4))
    np.testing.assert_allclose(target.cartesian_stiffness @ task.tangent, 20.0 * task.tangent)
    for j in (10, 100, 180):
        q = task.q_path[j] + np.array([0.0, 0.05, 0.0, -0.05])
        hand = exo.hand_position(q)
        q_eq, _ = task.command(0.0, q, np.zeros(4))
        relative = hand - task.path[0]
        projection = task.path[0] + (relative @ task.tangent) * task.tangent
        assert np.linalg.norm(exo.hand_position(q_eq) - projection) < 0.6e-3 + 1e-6


def test_transparent_feedforward_is_exo_only_gravity(exo, tasks):
    """tau_ff = rnea(exo + arm) - rnea(arm) at the measured q, v (Pinocchio, combined minus arm)."""
    task: TransparentTask = tasks["transparent"][0]
    arm_data, data = exo.arm_model.createData(), exo.model.createData()
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = exo.neutral() + rng.uniform(-0.3, 0.3, 4)
        q_eq, tau_ff = task.command(1.0, q, np.zeros(4))
        np.testing.assert_array_equal(q_eq, q)
        expected = pin.computeGeneralizedGravity(
            exo.model, data, q
        ) - pin.computeGeneralizedGravity(exo.arm_model, arm_data, q)
        np.testing.assert_allclose(tau_ff, expected, atol=1e-10)
        # and differs from the combined gravity by the arm's weight (the patient carries it)
        assert np.abs(tau_ff - exo.gravity(q)).max() > 0.1
        v = rng.uniform(-1.0, 1.0, 4)
        _, tau_v = task.command(1.0, q, v)
        zero = np.zeros(4)
        expected_v = pin.rnea(exo.model, data, q, v, zero) - pin.rnea(
            exo.arm_model, arm_data, q, v, zero
        )
        np.testing.assert_allclose(tau_v, expected_v, atol=1e-10)


def test_transparent_allocates_softer_than_stiff_comparison(exo):
    """Transparent mode's allocated stiffness is far below the stiff comparison's."""
    from exo_vsa.tasks import TransparentParams

    soft, stiff = (
        TransparentTask(),
        TransparentTask(params=TransparentParams(joint_stiffness=2000.0)),
    )
    stiffness = []
    for task in (soft, stiff):
        task.setup(exo, 2.0, DT)
        allocator = ImpedanceAllocator(exo)
        q = task.joint_ref.position[0]
        for _ in range(300):
            allocation = allocator.solve(q, task.target(0.0, q, np.zeros(4)))
        stiffness.append(allocation.stiffness)
    assert np.all(stiffness[0] < 0.1 * stiffness[1])


def test_resistive_opposes_motion(exo, tasks):
    """The rendered resistance opposes velocity and displacement from the start posture."""
    task: ResistiveTask = tasks["resistive"][0]
    q = np.array(task.params.start) + np.array([0.0, 0.3, 0.0, 0.3])
    v = np.array([0.0, 1.0, 0.0, 1.0])
    resistance = task.resistance(q, v, np.zeros(4))
    assert resistance[1] < 0.0 and resistance[3] < 0.0
    assert resistance[0] == 0.0 and resistance[2] == 0.0
    q_eq, tau_ff = task.command(0.0, q, v)
    np.testing.assert_array_equal(q_eq, q)
    np.testing.assert_allclose(tau_ff - resistance, task.gravity_models.exo_only(q, v), atol=1e-12)


def test_task_rejects_bad_impairment():
    """An impairment outside [0, 1] raises ParameterError naming the field."""
    for cls in TASKS.values():
        with pytest.raises(ParameterError, match="impairment"):
            cls(impairment=2.0)
    assert isinstance(PassiveROMTask(impairment=0.5).patient(), PatientModel)


def _ideal_spring_loop(exo, task, duration):
    """Closed loop with ideal springs (tau = tau_ff + k (q_eq - q), k from the real allocator at
    200 Hz), Pinocchio aba, semi-implicit Euler at 1 kHz; no actuator dynamics. Returns the
    joint errors (N, 4) [rad], the interaction torques (N, 4) [N·m] and the final q."""
    dt = 1e-3
    q = task.setup(exo, duration, dt)
    v = np.zeros(4)
    patient = task.patient()
    patient.reset(exo)
    allocator = ImpedanceAllocator(exo)
    data, arm_data = exo.model.createData(), exo.arm_model.createData()
    errors, interaction = [], []
    for i in range(int(duration / dt)):
        t = i * dt
        if i % 5 == 0:
            stiffness = allocator.solve(q, task.target(t, q, v)).stiffness
        q_eq, tau_ff = task.command(t, q, v)
        tau_patient = patient.torque(t, q, v).copy()
        a = pin.aba(exo.model, data, q, v, tau_ff + stiffness * (q_eq - q) + tau_patient)
        interaction.append(pin.rnea(exo.arm_model, arm_data, q, v, a) - tau_patient)
        v = v + dt * a
        q = q + dt * v
        errors.append(q - task.reference(t + dt)[0])
    return np.array(errors), np.array(interaction), q


def test_ideal_spring_loops_track_and_stay_in_limits(exo):
    """With ideal springs every task stays finite and inside the joint limits; passive ROM
    tracks within 0.5 deg RMS per joint and transparent mode keeps the RMS interaction torque
    below 0.5 N·m per joint, under a tenth of passive ROM's."""
    results = {}
    for name, cls in TASKS.items():
        errors, interaction, q = _ideal_spring_loop(exo, cls(), 2.5)
        assert np.isfinite(errors).all() and np.isfinite(interaction).all(), name
        assert np.all(q >= exo.lower) and np.all(q <= exo.upper), name
        results[name] = (np.sqrt((errors**2).mean(axis=0)), np.sqrt((interaction**2).mean(axis=0)))
    assert np.all(results["passive-rom"][0] < np.radians(0.5))
    assert np.all(results["transparent"][1] < 0.5)
    assert results["transparent"][1].max() < 0.1 * results["passive-rom"][1].max()


def test_every_task_has_a_hand_reference_matching_its_joint_reference(exo, tasks):
    """reference(t) gives a joint and a hand reference; the hand is FK of the joints (1e-6 m)."""
    for name, (task, _) in tasks.items():
        for t in TIMES:
            q_ref, hand_ref = task.reference(t)
            assert hand_ref is not None and hand_ref.shape == (3,), name
            assert np.linalg.norm(exo.hand_position(q_ref) - hand_ref) < 1e-6, name


def test_task_rejects_posture_outside_limits(exo):
    """A start posture outside the joint limits raises ParameterError naming it."""
    from exo_vsa.tasks import PassiveROMParams

    task = PassiveROMTask(params=PassiveROMParams(start=(0.3, 0.3, 0.0, -1.0)))
    with pytest.raises(ParameterError, match="start"):
        task.setup(exo, 1.0, DT)


@pytest.fixture(scope="module")
def ur5():
    import example_robot_data as erd

    path = erd.getModelPath("ur_description/urdf/ur5_robot.urdf")
    return load_exoskeleton(f"{path}/ur_description/urdf/ur5_robot.urdf")


@pytest.mark.parametrize("name", ["passive-rom", "transparent", "assist-reaching"])
def test_any_arm_tasks_run_on_the_ur5(ur5, name):
    """passive-rom, transparent and assist-reaching run on the UR5 (6 joints, no human arm):
    a finite 0.8 s run, no patient, inside the joint limits, no solver failure."""
    from exo_vsa.patients import NoPatient
    from exo_vsa.sim import simulate

    task = TASKS[name]()
    log = simulate(ur5, task, duration=0.8)
    assert log.error is None and len(log) == 800
    assert isinstance(task.patient(), NoPatient)
    assert np.isfinite(log.q).all() and log.q.shape[1] == 6
    assert np.all(log.q_ref >= ur5.lower - 1e-9) and np.all(log.q_ref <= ur5.upper + 1e-9)
    assert log.metrics["allocator_failures"] == 0
    if name == "passive-rom":  # stiff joint tracking: the hand stays on its path
        assert log.metrics["tracking_rms_hand_m"] < 0.01


def test_ur5_default_start_is_one_its_actuators_can_hold(ur5):
    """On another arm the default start posture needs at most a third of the nominal torque
    (the UR5's own neutral needs 59 N·m at the shoulder, above the DSO-VSA's 55.7)."""
    from exo_vsa.tasks.reference_task import supported_posture

    nominal = ur5.actuator_params[0].nominal_torque
    assert np.abs(ur5.gravity(ur5.neutral())).max() > nominal
    q = supported_posture(ur5)
    assert np.abs(ur5.gravity(q)).max() <= nominal / 3.0
    assert np.all(q >= ur5.lower) and np.all(q <= ur5.upper)
