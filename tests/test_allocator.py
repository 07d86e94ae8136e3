"""Tests of the OSQP impedance allocator (real Pinocchio model, real OSQP solves)."""

import math

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from exo_vsa.actuator import vsm
from exo_vsa.allocation import (
    AllocatorSettings,
    FrameNotFound,
    ImpedanceAllocator,
    ImpedanceTarget,
    loaded_cartesian_stiffness,
)
from exo_vsa.exceptions import ParameterError
from exo_vsa.robot import load_exoskeleton

RNG_SEED = 20261213
ELBOW_BENT = np.array([0.3, 0.5, 0.2, 1.0])  # [rad]


@pytest.fixture(scope="module")
def exo():
    """The default exoskeleton with its 50th-percentile patient."""
    return load_exoskeleton()


def random_posture(exo, rng):
    """A configuration drawn uniformly inside the joint limits [rad]."""
    return rng.uniform(exo.model.lowerPositionLimit, exo.model.upperPositionLimit)


def random_psd(rng, rank=3, scale=2000.0):
    """A random symmetric PSD 3x3 [N/m] of the given rank."""
    basis = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    eigenvalues = np.zeros(3)
    eigenvalues[:rank] = scale * 10 ** rng.uniform(-1.5, 0.0, size=rank)
    return (basis * eigenvalues) @ basis.T


def test_fast_path_matches_reference_assembly(exo):
    """The preallocated per-tick buffers equal build_problem's matrices."""
    allocator = ImpedanceAllocator(exo)
    target = ImpedanceTarget(
        cartesian_stiffness=np.diag([2000.0, 800.0, 50.0]),
        wrench=[1.0, -2.0, 3.0],
        joint_torque=[1.0, 2.0, -3.0, 0.5],
        joint_stiffness=[10.0, 20.0, 30.0, 40.0],
        joint_stiffness_weight=0.1,
    )
    problem = allocator.build(ELBOW_BENT, target)
    allocator.solve(ELBOW_BENT, target)  # a non-default previous command
    problem = allocator.build(ELBOW_BENT, target)
    demand, bounds = allocator._fill(allocator.jacobian(ELBOW_BENT), target)
    assert np.allclose(problem.P[allocator._p_index], allocator._px, rtol=1e-12, atol=0)
    assert np.allclose(problem.A[allocator._a_index], allocator._ax, rtol=1e-12, atol=1e-15)
    assert np.allclose(problem.q, allocator._q, rtol=1e-12, atol=1e-12)
    assert np.allclose(problem.u, allocator._u, rtol=1e-12)
    finite = np.isfinite(problem.l)
    assert np.allclose(problem.l[finite], allocator._l[finite])
    assert np.allclose(problem.torque_demand, demand)
    assert np.allclose(problem.compliance_bounds, bounds)


@pytest.mark.parametrize("rate_limit", [False, True])
def test_recovers_achievable_target(exo, rate_limit):
    """A K_d built from diagonal joint stiffness inside the bounds is recovered to 1e-3."""
    rng = np.random.default_rng(RNG_SEED)
    settings = AllocatorSettings(rate_limit=rate_limit)
    for _ in range(5):
        q = random_posture(exo, rng)
        allocator = ImpedanceAllocator(exo, settings)
        jacobian = allocator.jacobian(q)[:3]
        true = 10 ** rng.uniform(0.5, 3.0, size=4)  # [N·m/rad]
        compliance = (jacobian / true) @ jacobian.T
        target = ImpedanceTarget(cartesian_stiffness=np.linalg.inv(compliance))
        for _ in range(400 if rate_limit else 60):
            allocation = allocator.solve(q, target)
        assert allocation.status == "solved"
        assert np.allclose(allocation.stiffness, true, rtol=1e-3)


def scipy_objective(exo, allocator, q, stiffness_target, softness):
    """Independent bounded least squares (scipy BVLS) of the stiffness part."""
    jacobian = allocator.jacobian(q)[:3]
    eigenvalues, vectors = np.linalg.eigh(stiffness_target)
    kept = eigenvalues > 1e-9 * eigenvalues.max()
    rank = int(np.sum(kept))
    root = (vectors[:, kept] * np.sqrt(eigenvalues[kept])) @ vectors[:, kept].T
    projector = vectors[:, kept] @ vectors[:, kept].T
    columns = [np.outer(root @ jacobian[:, i], root @ jacobian[:, i]).ravel() for i in range(4)]
    a, b = np.array(columns).T, projector.ravel()
    assert softness == 0.0
    bounds = (allocator.joints.compliance_min, allocator.joints.compliance_max)
    result = lsq_linear(a, b, bounds=bounds, method="bvls", tol=1e-14)
    assert rank >= 1
    return float(np.sum((a @ result.x - b) ** 2))


def test_objective_matches_independent_solver(exo):
    """On 200 random postures and targets the objective is within 1e-3 of scipy's BVLS."""
    rng = np.random.default_rng(RNG_SEED + 1)
    settings = AllocatorSettings(rate_limit=False, softness_weight=0.0)
    allocator = ImpedanceAllocator(exo, settings)
    worst = 0.0
    for trial in range(200):
        q = random_posture(exo, rng)
        stiffness_target = random_psd(rng, rank=1 + trial % 3)
        target = ImpedanceTarget(cartesian_stiffness=stiffness_target)
        allocator.reset()
        for _ in range(60):  # the envelope rows let compliance at most double per solve
            allocation = allocator.solve(q, target)
        reference = scipy_objective(exo, allocator, q, stiffness_target, settings.softness_weight)
        gap = abs(allocation.objective - reference) / max(1.0, reference)
        worst = max(worst, gap)
    assert worst < 1e-3


def true_envelope(exo, allocation):
    """Torque the actuator can hold at the commanded pivot, from the VSM model [N·m]."""
    return np.array(
        [
            min(vsm.stiffness(p, pivot) * vsm.max_deflection(p, pivot), p.nominal_torque)
            for p, pivot in zip(exo.actuator_params, allocation.pivot, strict=True)
        ]
    )


def test_random_demands_stay_inside_true_envelope(exo):
    """10^4 random demands, feasible and not: every command inside the true envelope."""
    rng = np.random.default_rng(RNG_SEED + 2)
    allocator = ImpedanceAllocator(exo)
    statuses: dict[str, int] = {}
    corrected = 0
    stiffness_min = vsm.stiffness(exo.actuator_params[0], allocator.settings.pivot_min)
    stiffness_max = vsm.stiffness(exo.actuator_params[0], allocator.settings.pivot_max)
    for trial in range(10_000):
        if trial % 50 == 0:
            q = random_posture(exo, rng)
        target = ImpedanceTarget(
            cartesian_stiffness=random_psd(rng, rank=int(rng.integers(0, 4)), scale=5000.0),
            wrench=rng.normal(scale=[30, 30, 30, 3, 3, 3]),
            joint_torque=rng.normal(scale=20.0, size=4) * (10.0 if trial % 7 == 0 else 1.0),
        )
        allocation = allocator.solve(q, target)
        statuses[allocation.status] = statuses.get(allocation.status, 0) + 1
        corrected += int(allocation.envelope_corrected.any())
        envelope = true_envelope(exo, allocation)
        assert np.all(np.abs(allocation.torque) <= envelope * (1 + 1e-12))
        assert np.all(allocation.stiffness >= stiffness_min * (1 - 1e-9))
        assert np.all(allocation.stiffness <= stiffness_max * (1 + 1e-9))
        assert np.isfinite(allocation.torque).all() and np.isfinite(allocation.pivot).all()
    assert statuses.get("solved", 0) >= 9_900, statuses
    assert corrected == 0  # the conservative rows kept every solved torque inside


def test_rate_limit_holds_across_ticks(exo):
    """The pivot moves at most pivot_rate * period per solve, even for jumping targets."""
    settings = AllocatorSettings()
    allocator = ImpedanceAllocator(exo, settings)
    step = exo.actuator_params[0].stroke / exo.actuator_params[0].stiffness_variation_time
    step *= settings.period
    previous = np.full(4, settings.initial_pivot)
    soft = ImpedanceTarget(joint_stiffness=np.full(4, 0.1))
    stiff = ImpedanceTarget(joint_stiffness=np.full(4, 5e4))
    limited = 0
    for tick in range(400):
        allocation = allocator.solve(ELBOW_BENT, stiff if (tick // 60) % 2 else soft)
        assert np.all(np.abs(allocation.pivot - previous) <= step * (1 + 1e-9))
        limited += int(allocation.rate_limited.any())
        previous = allocation.pivot
    assert limited > 50  # the limit was actually active


def test_singular_postures_return_finite_commands(exo):
    """Gimbal-like and outstretched postures give finite commands and stiffness."""
    allocator = ImpedanceAllocator(exo)
    target = ImpedanceTarget(cartesian_stiffness=np.diag([1000.0, 1000.0, 1000.0]))
    for q in (np.zeros(4), np.array([0.0, math.pi / 2, 0.0, 0.0]), np.array([1.2, 0.0, 0.0, 0.0])):
        for _ in range(20):
            allocation = allocator.solve(q, target)
        assert np.isfinite(allocation.stiffness).all()
        assert np.isfinite(allocation.torque).all()
        assert np.isfinite(allocation.cartesian_stiffness).all()


def test_achieved_cartesian_stiffness_is_the_congruence(exo):
    """Allocation.cartesian_stiffness equals (J diag(c) J^T)^-1 from Pinocchio's Jacobian."""
    import pinocchio as pin

    allocator = ImpedanceAllocator(exo)
    allocation = allocator.solve(ELBOW_BENT, ImpedanceTarget(cartesian_stiffness=np.eye(3) * 500))
    data = exo.model.createData()
    frame = exo.model.getFrameId(exo.hand_frame)
    jac = pin.computeFrameJacobian(exo.model, data, ELBOW_BENT, frame, pin.LOCAL_WORLD_ALIGNED)
    jac = jac[:3, list(exo.v_indices)]
    expected = np.linalg.inv(jac @ np.diag(1.0 / allocation.stiffness) @ jac.T)
    assert np.allclose(allocation.cartesian_stiffness, expected, rtol=1e-9)


def test_infeasible_torque_is_cut_and_reported(exo):
    """A demand above the nominal torque is cut to envelope_use x the envelope and flagged."""
    allocator = ImpedanceAllocator(exo)
    target = ImpedanceTarget(joint_torque=[100.0, 0.0, 0.0, 0.0])
    for _ in range(300):
        allocation = allocator.solve(ELBOW_BENT, target)
    assert allocation.torque_cut[0] and not allocation.torque_cut[1:].any()
    assert allocation.cut
    use = allocator.settings.envelope_use
    assert allocation.torque[0] == pytest.approx(use * true_envelope(exo, allocation)[0], rel=2e-3)
    assert np.allclose(allocator.torque_limit(allocation), use * true_envelope(exo, allocation))


def test_feedforward_torque_gets_lowest_stiffness(exo):
    """With no stiffness task, a torque is delivered with the softest stiffness that holds it."""
    allocator = ImpedanceAllocator(exo)
    target = ImpedanceTarget(joint_torque=[5.0, -3.0, 1.0, 2.0])
    for _ in range(300):
        allocation = allocator.solve(ELBOW_BENT, target)
    assert not allocation.cut
    assert np.allclose(allocation.torque, target.joint_torque, atol=2e-3)
    envelope = true_envelope(exo, allocation) * allocator.settings.envelope_use
    assert np.all(envelope <= np.abs(target.joint_torque) * 1.01)  # no stiffer than needed


def test_solver_failure_falls_back_and_never_raises(exo):
    """An iteration cap of 1 makes OSQP fail: safe command, flagged, counted, cold restart."""
    allocator = ImpedanceAllocator(exo, max_iter=1)
    target = ImpedanceTarget(cartesian_stiffness=np.eye(3) * 800, joint_torque=[80, 0, 0, 0])
    before = allocator.compliance.copy()
    allocation = allocator.solve(ELBOW_BENT, target)
    assert allocation.fallback and allocation.status != "solved"
    assert np.allclose(allocation.compliance, before)
    assert abs(allocation.torque[0]) <= true_envelope(exo, allocation)[0]
    assert allocation.torque_cut[0]
    assert allocator.failures == 1 and allocator._cold


def test_load_term_of_the_congruence_is_first_order_in_the_load(exo):
    """The omitted load term vanishes with the load and grows linearly with it (measured)."""
    stiffness = np.full(4, 200.0)  # [N·m/rad]
    allocator = ImpedanceAllocator(exo)
    unloaded = np.linalg.inv(
        (allocator.jacobian(ELBOW_BENT)[:3] / stiffness) @ allocator.jacobian(ELBOW_BENT)[:3].T
    )
    changes = []
    for force in (0.0, 10.0, 20.0):  # [N] downward hand load
        wrench = np.array([0.0, 0.0, -force, 0.0, 0.0, 0.0])
        loaded = loaded_cartesian_stiffness(exo, ELBOW_BENT, stiffness, wrench)
        changes.append(np.linalg.norm(loaded - unloaded) / np.linalg.norm(unloaded))
    assert changes[0] < 1e-9
    assert changes[2] == pytest.approx(2.0 * changes[1], rel=0.1)
    assert changes[2] < 0.2  # 20 N at 200 N·m/rad: measured about 8 % on this arm


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"cartesian_stiffness": [[1, 2, 0], [0, 1, 0], [0, 0, 1]]}, "cartesian_stiffness"),
        ({"cartesian_stiffness": np.diag([1.0, -5.0, 1.0])}, "cartesian_stiffness"),
        ({"cartesian_stiffness": np.full((3, 3), np.nan)}, "cartesian_stiffness"),
        ({"cartesian_stiffness": np.eye(2)}, "cartesian_stiffness"),
        ({"wrench": [1.0, 2.0]}, "wrench"),
        ({"wrench": [np.inf, 0, 0]}, "wrench"),
        ({"joint_torque": [np.nan, 0, 0, 0]}, "joint_torque"),
        ({"joint_stiffness": [-1.0, 1, 1, 1]}, "joint_stiffness"),
        ({"torque_weight": -1.0}, "torque_weight"),
    ],
)
def test_bad_targets_raise(kwargs, field):
    """Bad targets raise ParameterError naming the field, at construction."""
    with pytest.raises(ParameterError, match=field):
        ImpedanceTarget(**kwargs)


def test_bad_solve_inputs_raise_before_osqp(exo):
    """Wrong q shape, NaN q, wrong per-joint sizes, unknown frame: raise, OSQP never set up."""
    allocator = ImpedanceAllocator(exo)
    with pytest.raises(ParameterError, match="q"):
        allocator.solve(np.zeros(3), ImpedanceTarget())
    with pytest.raises(ParameterError, match="q"):
        allocator.solve(np.full(4, np.nan), ImpedanceTarget())
    with pytest.raises(ParameterError, match="joint_torque"):
        allocator.solve(ELBOW_BENT, ImpedanceTarget(joint_torque=np.zeros(5)))
    with pytest.raises(FrameNotFound, match="no_such_frame"):
        allocator.solve(ELBOW_BENT, ImpedanceTarget(frame="no_such_frame"))
    assert allocator._solver is None


def test_settings_validation():
    """AllocatorSettings refuses inconsistent or non-finite values, naming them."""
    with pytest.raises(ParameterError, match="pivot_min"):
        AllocatorSettings(pivot_min=0.05, pivot_max=0.04)
    with pytest.raises(ParameterError, match="period"):
        AllocatorSettings(period=0.0)
    with pytest.raises(ParameterError, match="pivot_rate"):
        AllocatorSettings(pivot_rate=math.nan)


def test_symmetric_option_fast_path_matches_reference(exo):
    """With symmetric_weight > 0 the per-tick buffers still equal build_problem's matrices."""
    allocator = ImpedanceAllocator(exo, AllocatorSettings(symmetric_weight=1.0))
    target = ImpedanceTarget(cartesian_stiffness=np.diag([2000.0, 800.0, 50.0]), wrench=[1, 2, 3])
    allocator.solve(ELBOW_BENT, target)
    problem = allocator.build(ELBOW_BENT, target)
    allocator._fill(allocator.jacobian(ELBOW_BENT), target)
    assert np.allclose(problem.P[allocator._p_index], allocator._px, rtol=1e-10, atol=1e-12)
    assert np.allclose(problem.q, allocator._q, rtol=1e-10, atol=1e-12)


def test_symmetric_option_still_recovers_achievable_targets(exo):
    """An achievable K_d is a zero-cost fixed point of the symmetric match too (1e-3)."""
    rng = np.random.default_rng(RNG_SEED + 5)
    settings = AllocatorSettings(rate_limit=False, symmetric_weight=1.0)
    for _ in range(3):
        q = random_posture(exo, rng)
        allocator = ImpedanceAllocator(exo, settings)
        jacobian = allocator.jacobian(q)[:3]
        true = 10 ** rng.uniform(0.5, 3.0, size=4)  # [N·m/rad]
        target = ImpedanceTarget(cartesian_stiffness=np.linalg.inv((jacobian / true) @ jacobian.T))
        for _ in range(400):
            allocation = allocator.solve(q, target)
        assert np.allclose(allocation.stiffness, true, rtol=1e-3)


def test_symmetric_option_misses_unreachable_targets_less(exo):
    """diag(2000, 2000, 50) N/m at ELBOW_BENT: the worst |log(achieved/asked)| per axis shrinks
    by more than a factor 10 in ratio."""
    worst = {}
    for weight in (0.0, 1.0):
        settings = AllocatorSettings(rate_limit=False, symmetric_weight=weight, softness_weight=0.0)
        allocator = ImpedanceAllocator(exo, settings)
        target = ImpedanceTarget(cartesian_stiffness=np.diag([2000.0, 2000.0, 50.0]))
        for _ in range(150):
            allocation = allocator.solve(ELBOW_BENT, target)
        assert allocation.status == "solved"
        achieved = np.diag(allocation.cartesian_stiffness)
        worst[weight] = float(np.abs(np.log(achieved / np.array([2000.0, 2000.0, 50.0]))).max())
    assert worst[0.0] > math.log(1000.0)  # measured 9.1: one axis ~9000 x too stiff
    assert worst[1.0] < worst[0.0] - math.log(10.0)  # measured 4.9: at least 10 x closer
