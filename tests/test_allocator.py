"""Tests of the OSQP impedance allocator (real Pinocchio model, real OSQP solves)."""

import math

import allocation_reference as reference
import numpy as np
import pytest
from scipy.optimize import lsq_linear

from exo_vsa.actuator import vsm
from exo_vsa.allocation import (
    AllocatorSettings,
    FrameNotFound,
    ImpedanceAllocator,
    ImpedanceTarget,
    OSQPSolver,
    loaded_cartesian_stiffness,
)
from exo_vsa.allocation.osqp_solver import INFINITY
from exo_vsa.exceptions import ParameterError
from exo_vsa.robot import load_exoskeleton

RNG_SEED = 20261213
ELBOW_BENT = np.array([0.3, 0.5, 0.2, 1.0])  # [rad]


@pytest.fixture(scope="module")
def exo():
    """The default exoskeleton with its 50th-percentile patient."""
    return load_exoskeleton()


#: A target's match terms alone: no nominal pull, no swivel term (they decide what the match
#: leaves open, so with them an achievable target's flat directions follow the pull instead).
MATCH_ONLY = {"nominal_weight": 0.0, "swivel_stiffness": None}


def random_posture(exo, rng):
    """A configuration drawn uniformly inside the joint limits [rad]."""
    return rng.uniform(exo.model.lowerPositionLimit, exo.model.upperPositionLimit)


def random_psd(rng, rank=3, scale=2000.0):
    """A random symmetric PSD 3x3 [N/m] of the given rank."""
    basis = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    eigenvalues = np.zeros(3)
    eigenvalues[:rank] = scale * 10 ** rng.uniform(-1.5, 0.0, size=rank)
    return (basis * eigenvalues) @ basis.T


def random_state(exo, rng, allocator, trial):
    """A posture, a target (every term in turn) and a previous command for ``allocator``."""
    q = random_posture(exo, rng)
    n = allocator.n
    target = ImpedanceTarget(
        cartesian_stiffness=random_psd(rng, rank=trial % 4),
        wrench=rng.normal(scale=[20, 20, 20, 2, 2, 2]) if trial % 2 else None,
        joint_torque=rng.normal(scale=5.0, size=n) if trial % 3 else None,
        joint_stiffness=10 ** rng.uniform(0.5, 3.0, size=n) if trial % 5 == 0 else None,
        joint_stiffness_weight=rng.uniform(0.0, 1.0, size=n) if trial % 10 == 0 else 0.2,
        torque_weight=1.0 if trial % 4 else 0.3,
    )
    stiffness = 10 ** rng.uniform(-1.5, 4.5, size=n)  # [N·m/rad], some outside the range
    allocator.reset(stiffness)
    return q, target


@pytest.mark.parametrize("symmetric_weight", [0.0, 1.0])
@pytest.mark.parametrize("rate_limit", [True, False])
def test_buffers_match_independent_assembly(exo, symmetric_weight, rate_limit):
    """build() (the buffers OSQP is given) equals the independent dense assembly to 1e-9."""
    rng = np.random.default_rng(RNG_SEED + 10)
    settings = AllocatorSettings(symmetric_weight=symmetric_weight, rate_limit=rate_limit)
    allocator = ImpedanceAllocator(exo, settings)
    for trial in range(40):
        q, target = random_state(exo, rng, allocator, trial)
        previous = allocator.compliance.copy()
        problem = allocator.build(q, target)
        expected = reference.build_problem(
            allocator.jacobian(q), target, previous, allocator.params, settings
        )
        pairs = {
            "P": (problem.P, expected.P),
            "q": (problem.q, expected.q),
            "A": (problem.A, expected.A),
            "u": (problem.u, expected.u),
            "compliance_bounds": (problem.compliance_bounds, expected.compliance_bounds),
            "torque_demand": (problem.torque_demand, expected.torque_demand),
            "w_soft": (problem.regularisation[0], expected.w_soft),
            "w_prox": (problem.regularisation[1], expected.w_prox),
        }
        for name, (actual, wanted) in pairs.items():
            tolerance = 1e-12 * max(1.0, float(np.abs(wanted).max()))
            np.testing.assert_allclose(actual, wanted, rtol=1e-9, atol=tolerance, err_msg=name)
        np.testing.assert_array_equal(np.isinf(problem.l), np.isinf(expected.l))
        finite = np.isfinite(expected.l)
        np.testing.assert_allclose(problem.l[finite], expected.l[finite], rtol=1e-9)
        assert problem.constant == pytest.approx(expected.constant, rel=1e-9, abs=1e-12)
        np.testing.assert_allclose(
            allocator.compliance_bounds(), expected.compliance_bounds, rtol=1e-9
        )


def scipy_qp(problem):
    """Minimise the dense QP with scipy's trust-constr (independent of OSQP), diagonally
    scaled, from the feasible point "no change, no torque" [-]."""
    from scipy.optimize import LinearConstraint, minimize

    n = len(problem.q) // 2
    scale = 1.0 / np.sqrt(np.diag(problem.P))  # x = scale * z
    hessian, linear = problem.P * np.outer(scale, scale), problem.q * scale
    start = np.concatenate([np.clip(1.0, problem.l[:n], problem.u[:n]), np.zeros(n)])
    result = minimize(
        lambda z: 0.5 * z @ hessian @ z + linear @ z,
        start / scale,
        jac=lambda z: hessian @ z + linear,
        hess=lambda z: hessian,
        constraints=[LinearConstraint(problem.A * scale, problem.l, problem.u)],
        method="trust-constr",
        options={"gtol": 1e-12, "xtol": 1e-14, "maxiter": 5000},
    )
    assert result.status in (1, 2), result.message
    return scale * result.x


def test_solution_matches_independent_scipy_solve(exo):
    """On 40 random states OSQP's solution of the independently assembled QP is feasible, has
    scipy's minimum (1e-6 relative) and lies within 1e-3 of scipy's minimiser (flat valleys);
    the reported objective is the QP's plus its constant, less the regularisation."""
    rng = np.random.default_rng(RNG_SEED + 11)
    allocator = ImpedanceAllocator(exo, AllocatorSettings(eps=1e-10, max_iter=200_000))
    n = allocator.n
    for trial in range(40):
        q, target = random_state(exo, rng, allocator, trial)
        previous = allocator.compliance.copy()
        expected = reference.build_problem(
            allocator.jacobian(q), target, previous, allocator.params, allocator.settings
        )
        allocation = allocator.solve(q, target)
        assert allocation.status == "solved"
        x_osqp, x_scipy = allocator.solution.x, scipy_qp(expected)
        row_values = expected.A @ x_osqp
        assert np.all(row_values <= expected.u + 1e-6) and np.all(row_values >= expected.l - 1e-6)
        assert np.abs(x_osqp - x_scipy).max() < 1e-3

        def qp_objective(x, e=expected):
            """The objective OSQP minimises [-]."""
            return 0.5 * x @ e.P @ x + e.q @ x

        minimum = qp_objective(x_scipy)
        # OSQP's iterate may lie below scipy's minimum by what its residual tolerance allows
        # (measured 3e-7 relative on one state with the default determinacy terms)
        assert abs(qp_objective(x_osqp) - minimum) < 1e-6 * max(1.0, abs(minimum))
        regularisation = -expected.w_soft @ x_osqp[:n] + expected.w_prox @ (x_osqp[:n] - 1) ** 2
        reported = qp_objective(x_osqp) + expected.constant - regularisation
        # the stiffness-relative constant ||2 M0^+ - P||^2 hangs on M0's smallest eigenvalue,
        # whose rounding error is eps ||M0||: the kernel's explicit sums and the reference's
        # BLAS products differ there by up to ~1e-8 relative (measured 1.8e-9 on one state)
        assert allocation.objective == pytest.approx(reported, rel=1e-7, abs=1e-9)


def test_adapter_reports_failure_and_cold_starts():
    """OSQPSolver: a solved record on a small QP, a failure as data and a cold restart."""
    P = np.array([[4.0, 1.0], [0.0, 2.0]])  # upper triangle
    rows_p, columns_p = np.array([0, 0, 1]), np.array([0, 1, 1])
    rows_a, columns_a = np.array([0, 1]), np.array([0, 1])
    values_p = P[rows_p, columns_p].copy()
    q, values_a = np.array([1.0, 1.0]), np.ones(2)
    lower, upper = np.full(2, -INFINITY), np.array([10.0, 10.0])
    solver = OSQPSolver((rows_p, columns_p), (rows_a, columns_a), (2, 2), verbose=False)
    assert not solver.ready
    solution = solver.solve(values_p, q, values_a, lower, upper)
    dense = np.array([[4.0, 1.0], [1.0, 2.0]])
    assert solution.found and solution.status == "solved" and solver.ready and not solver.cold
    np.testing.assert_allclose(solution.x, np.linalg.solve(dense, -q), atol=1e-3)
    assert solution.iterations > 0 and solution.solve_time > 0.0
    assert solution.obj_val == pytest.approx(-0.5 * q @ np.linalg.solve(dense, q), rel=1e-3)
    failing = OSQPSolver(
        (rows_p, columns_p), (rows_a, columns_a), (2, 2), verbose=False, max_iter=1
    )
    solution = failing.solve(values_p, q, values_a, lower, upper)
    assert not solution.found and solution.status != "solved" and failing.cold
    broken = failing.solve(values_p[:1], q, values_a, lower, upper)  # wrong size: OSQP raises
    assert broken.status.startswith("error") and not broken.found and broken.x is None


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
        target = ImpedanceTarget(cartesian_stiffness=np.linalg.inv(compliance), **MATCH_ONLY)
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
    bounds = (allocator.joints["compliance_min"], allocator.joints["compliance_max"])
    result = lsq_linear(a, b, bounds=bounds, method="bvls", tol=1e-14)
    assert rank >= 1
    return float(np.sum((a @ result.x - b) ** 2))


@pytest.mark.slow  # tens of seconds with NUMBA_DISABLE_JIT=1
def test_objective_matches_independent_solver(exo):
    """On 200 random postures and targets the objective is within 1e-3 of scipy's BVLS."""
    rng = np.random.default_rng(RNG_SEED + 1)
    settings = AllocatorSettings(rate_limit=False, softness_weight=0.0, symmetric_weight=0.0)
    allocator = ImpedanceAllocator(exo, settings)
    worst = 0.0
    for trial in range(200):
        q = random_posture(exo, rng)
        stiffness_target = random_psd(rng, rank=1 + trial % 3)
        target = ImpedanceTarget(cartesian_stiffness=stiffness_target, **MATCH_ONLY)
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


@pytest.mark.slow  # tens of seconds with NUMBA_DISABLE_JIT=1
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
    assert allocator.failures == 1 and allocator.solver.cold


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
    assert not allocator.solver.ready


def test_settings_validation():
    """AllocatorSettings refuses inconsistent or non-finite values, naming them."""
    with pytest.raises(ParameterError, match="pivot_min"):
        AllocatorSettings(pivot_min=0.05, pivot_max=0.04)
    with pytest.raises(ParameterError, match="period"):
        AllocatorSettings(period=0.0)
    with pytest.raises(ParameterError, match="pivot_rate"):
        AllocatorSettings(pivot_rate=math.nan)


def test_symmetric_option_still_recovers_achievable_targets(exo):
    """An achievable K_d is a zero-cost fixed point of the symmetric match too (hand stiffness
    to 1e-3)."""
    rng = np.random.default_rng(RNG_SEED + 5)
    settings = AllocatorSettings(rate_limit=False, symmetric_weight=1.0)
    for _ in range(3):
        q = random_posture(exo, rng)
        allocator = ImpedanceAllocator(exo, settings)
        jacobian = allocator.jacobian(q)[:3]
        true = 10 ** rng.uniform(0.5, 3.0, size=4)  # [N·m/rad]
        target = ImpedanceTarget(
            cartesian_stiffness=np.linalg.inv((jacobian / true) @ jacobian.T), **MATCH_ONLY
        )
        for _ in range(400):
            allocation = allocator.solve(q, target)
        # zero cost: the hand stiffness is recovered (a joint whose axis passes close to the
        # hand is flat to 1e-3 here, e.g. 307 vs 362 N·m/rad, within OSQP's tolerance)
        asked = target.cartesian_stiffness
        error = np.linalg.norm(allocation.cartesian_stiffness - asked) / np.linalg.norm(asked)
        assert error < 1e-3


def test_symmetric_option_misses_unreachable_targets_less(exo):
    """diag(2000, 2000, 50) N/m at ELBOW_BENT: the worst |log(achieved/asked)| per axis shrinks
    by more than a factor 10 in ratio."""
    worst = {}
    for weight in (0.0, 1.0):
        settings = AllocatorSettings(rate_limit=False, symmetric_weight=weight, softness_weight=0.0)
        allocator = ImpedanceAllocator(exo, settings)
        target = ImpedanceTarget(cartesian_stiffness=np.diag([2000.0, 2000.0, 50.0]), **MATCH_ONLY)
        for _ in range(150):
            allocation = allocator.solve(ELBOW_BENT, target)
        assert allocation.status == "solved"
        achieved = np.diag(allocation.cartesian_stiffness)
        worst[weight] = float(np.abs(np.log(achieved / np.array([2000.0, 2000.0, 50.0]))).max())
    assert worst[0.0] > math.log(1000.0)  # measured 9.1: one axis ~9000 x too stiff
    assert worst[1.0] < worst[0.0] - math.log(10.0)  # measured 4.9: at least 10 x closer


def test_torque_limit_of_an_older_allocation(exo):
    """torque_limit of an allocation that is not the last one is envelope_use x the VSM's
    envelope at that allocation's stiffness (the law, not the solve's cached values)."""
    allocator = ImpedanceAllocator(exo)
    first = allocator.solve(ELBOW_BENT, ImpedanceTarget(joint_torque=[5.0, -3.0, 1.0, 2.0]))
    for _ in range(20):
        allocator.solve(ELBOW_BENT, ImpedanceTarget(joint_stiffness=np.full(4, 2e3)))
    use = allocator.settings.envelope_use
    np.testing.assert_allclose(
        allocator.torque_limit(first), use * true_envelope(exo, first), rtol=1e-12
    )


def test_frame_not_found_lists_the_frames(exo):
    """FrameNotFound is the package's exception (also from exo_vsa.allocation) and lists the
    model's frames."""
    from exo_vsa import exceptions

    assert FrameNotFound is exceptions.FrameNotFound
    with pytest.raises(exceptions.FrameNotFound) as raised:
        ImpedanceAllocator(exo).jacobian(ELBOW_BENT, "no_such_frame")
    assert exo.hand_frame in raised.value.frames
    assert exo.hand_frame in str(raised.value)


def test_c_api_solves_bit_for_bit_as_the_binding(exo):
    """OSQP through its C API (``allocation.osqp_capi``, the default where its layout check
    passes; after the first set-up the whole solve runs compiled, ``kernel.solve``) and
    through the ``osqp`` binding: the same statuses, iterations and allocations, bit for bit,
    along 200 solves of a moving posture and a rotating target; stops at the iteration limit
    (refreshed on a fresh set-up, then the safe command) are the same on both."""
    from exo_vsa._numba import jit_disabled
    from exo_vsa.allocation.osqp_capi import Engine, library

    assert library() is not None  # the wheel's library reads back OSQP's defaults
    rng = np.random.default_rng(RNG_SEED)
    for max_iter in (4000, 3):
        c_api = ImpedanceAllocator(exo, max_iter=max_iter)
        binding = ImpedanceAllocator(exo, max_iter=max_iter)
        binding.solver.c_api = False
        assert c_api.solver.c_api
        q0 = exo.neutral()
        for k in range(200 if max_iter > 3 else 20):
            q = q0 + 0.3 * np.sin(0.01 * k + np.arange(4))
            axes, _ = np.linalg.qr(rng.normal(size=(3, 3)))
            stiffness = axes @ np.diag(10 ** rng.uniform(2.0, 3.5, size=3)) @ axes.T
            target = ImpedanceTarget(cartesian_stiffness=stiffness)
            a, b = c_api.solve(q, target), binding.solve(q, target)
            assert c_api.solution.status == binding.solution.status
            assert a.iterations == b.iterations and a.fallback == b.fallback
            np.testing.assert_array_equal(a.stiffness, b.stiffness)
            np.testing.assert_array_equal(a.torque, b.torque)
        assert isinstance(c_api.solver._engine, Engine)
        assert not isinstance(binding.solver._engine, Engine)
        # after the first set-up the solves ran compiled (kernel.solve; with the JIT off
        # through the C API from Python), the binding's never
        compiled = c_api.solver.compiled_engine(c_api._vectors) is not None
        assert compiled == (not jit_disabled())
        assert binding.solver.compiled_engine(binding._vectors) is None
        assert c_api.failures == binding.failures
        assert (c_api.failures > 0) == (max_iter == 3)


def test_c_api_engine_checks_arrays_before_osqp_reads_them():
    """The C engine refuses an array of the wrong length, dtype or layout with ValueError
    before its address reaches OSQP, and an unknown setting by name."""
    from exo_vsa.allocation.osqp_capi import Engine

    p = (np.array([4.0, 1.0, 2.0]), np.array([0, 0, 1]), np.array([0, 1, 3]))
    a = (np.ones(2), np.array([0, 1]), np.array([0, 1, 2]))
    q, lower, upper = np.ones(2), np.full(2, -INFINITY), np.full(2, 10.0)
    engine = Engine(p, q, a, lower, upper, {"verbose": False})
    assert engine.solve() == 0 and engine.info.status == b"solved"
    np.testing.assert_allclose(engine.x, np.linalg.solve([[4.0, 1.0], [1.0, 2.0]], -q), atol=1e-3)
    for bad in (np.ones(2), np.ones(3, dtype=np.float32), np.ones(6)[::2]):
        with pytest.raises(ValueError, match="P_x"):
            engine.update_data_mat(bad, np.ones(2))
    with pytest.raises(ValueError, match="unknown OSQP setting"):
        Engine(p, q, a, lower, upper, {"no_such_setting": 1})
    with pytest.raises(ValueError, match="CSC"):
        Engine((p[0], p[1], np.array([0, 1, 4])), q, a, lower, upper, {"verbose": False})
    engine.close()
    engine.close()  # idempotent
    assert engine.x is None and engine.info is None  # the views of freed memory are gone


def _stalling_allocator(exo, **settings):
    """An allocator whose OSQP stops at its 3-iteration limit on every solve."""
    return ImpedanceAllocator(exo, max_iter=3, **settings)


def test_a_refused_fresh_set_up_is_a_failure_and_the_next_solve_runs(exo, monkeypatch):
    """After a stop at the iteration limit the solve is refreshed on a fresh set-up; when
    OSQP refuses that set-up, the solve is a failure as data (the safe command) and the next
    solve still runs (it sets OSQP up again), on the C API as through the binding."""
    from exo_vsa.allocation import osqp_solver

    target = ImpedanceTarget(cartesian_stiffness=np.diag([800.0, 300.0, 500.0]))
    for c_api in (True, False):
        allocator = _stalling_allocator(exo)
        allocator.solver.c_api = c_api
        allocator.solve(exo.neutral(), target)
        real = osqp_solver.OSQPSolver._setup
        refusals = []

        def refuse(self, *args, real=real, refusals=refusals):  # the refresh's set-up fails
            if not refusals:
                refusals.append(1)
                raise RuntimeError("refused")
            return real(self, *args)

        monkeypatch.setattr(osqp_solver.OSQPSolver, "_setup", refuse)
        failed = allocator.solve(exo.neutral(), target)
        assert failed.fallback and allocator.solution.status == "error: RuntimeError"
        after = allocator.solve(exo.neutral(), target)  # no exception: set up anew
        assert allocator.solver.ready and after.fallback  # (still stalling at 3 iterations)
        monkeypatch.undo()


def test_osqp_time_of_a_refreshed_solve_counts_both_attempts(exo):
    """A solve refreshed after a stop at the iteration limit reports OSQP's time of both
    attempts (the stalled one and the fresh set-up's), on the compiled path too."""
    allocator = _stalling_allocator(exo)
    target = ImpedanceTarget(cartesian_stiffness=np.diag([800.0, 300.0, 500.0]))
    for _ in range(3):
        allocation = allocator.solve(exo.neutral(), target)
        second = allocator.solution
        assert allocator.solver.refreshes > 0
        assert allocation.osqp_time > second.setup_time + second.update_time + second.solve_time


def test_binding_setting_names_are_taken_and_unknown_ones_refused(exo):
    """The binding's old names (``polish``, ``warm_start``) work on the C API, settings only
    the binding converts (``solver_type``) select it, and an unknown name is a
    ParameterError at construction (before any solve)."""
    from exo_vsa.allocation.osqp_capi import Engine

    target = ImpedanceTarget(cartesian_stiffness=np.diag([800.0, 300.0, 500.0]))
    allocator = ImpedanceAllocator(exo, polish=False, warm_start=True)
    assert allocator.solver.c_api and not allocator.solve(exo.neutral(), target).fallback
    assert isinstance(allocator.solver._engine, Engine)
    direct = ImpedanceAllocator(exo, solver_type="direct")
    assert not direct.solver.c_api
    with pytest.warns(DeprecationWarning):  # the binding's own warning for the old name
        ImpedanceAllocator(exo, polish=False, solver_type="direct").solve(exo.neutral(), target)
    with pytest.raises(ParameterError, match="no_such_setting"):
        ImpedanceAllocator(exo, no_such_setting=1)


def test_a_ctrl_c_osqp_caught_is_raised_again(exo):
    """OSQP catches a SIGINT during its solve itself (status ``interrupted``); the adapter
    raises it again, so that Python's handling of Ctrl-C (KeyboardInterrupt here) happens."""
    from exo_vsa.allocation.osqp_solver import INTERRUPTED
    from exo_vsa.allocation.records import SOLVE_RESULT

    allocator = ImpedanceAllocator(exo)
    allocator.solve(exo.neutral(), ImpedanceTarget(cartesian_stiffness=np.eye(3) * 500.0))
    outcome = np.zeros(1, dtype=SOLVE_RESULT)[0]
    outcome["stage"], outcome["status"] = 2, INTERRUPTED
    with pytest.raises(KeyboardInterrupt):
        allocator.solver.solved(allocator.solver._engine, outcome.tolist())
