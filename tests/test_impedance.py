"""The impedance the patient feels: symmetric miss, determined solution, measured pivots,
hybrid split (allocator side; the simulator side is in ``tests/test_rendering.py``)."""

import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import minimize

from exo_vsa.actuator import laws
from exo_vsa.allocation import ImpedanceAllocator, ImpedanceTarget
from exo_vsa.allocation.hybrid import (
    active_part,
    physical_part,
    softening_part,
    softening_scale,
    stiffening_part,
)
from exo_vsa.allocation.miss import axis_misses, worst_axis_miss
from exo_vsa.robot import load_exoskeleton
from exo_vsa.sim import SimSettings, Simulator
from exo_vsa.tasks import AssistReachingTask

SEED = 12


@pytest.fixture(scope="module")
def exo():
    """The default exoskeleton with its patient's arm."""
    return load_exoskeleton()


def _hand_stiffness(translational, log_stiffness):
    """``(J K_q^-1 J^T)^-1`` [N/m] for joint stiffness ``exp(log_stiffness)``."""
    return np.linalg.inv((translational * np.exp(-log_stiffness)) @ translational.T)


def minimax_miss(translational, asked, low, high, starts):
    """scipy SLSQP on the epigraph ``min t, |ln lambda_i(K_x(x))| <= t`` over the log-stiffness
    box [low, high] from several starts; the best worst-axis miss found [-]."""
    eigenvalues, axes = np.linalg.eigh(asked)
    root_inverse = axes / np.sqrt(eigenvalues)

    def log_eigenvalues(z):
        relative = root_inverse.T @ _hand_stiffness(translational, z[:-1]) @ root_inverse
        return np.log(np.linalg.eigvalsh(relative))

    best = math.inf
    for start in starts:
        start = np.clip(start, low, high)
        first = float(np.abs(log_eigenvalues(np.append(start, 0.0))).max())
        result = minimize(
            lambda z: z[-1],
            np.append(start, first),
            method="SLSQP",
            constraints=[
                {"type": "ineq", "fun": lambda z: z[-1] - log_eigenvalues(z)},
                {"type": "ineq", "fun": lambda z: z[-1] + log_eigenvalues(z)},
            ],
            bounds=[*zip(low, high, strict=True), (0.0, None)],
            options={"maxiter": 500, "ftol": 1e-10},
        )
        found = np.clip(result.x[:-1], low, high)
        found_miss = worst_axis_miss(asked, _hand_stiffness(translational, found))
        best = min(best, first, found_miss)
    return best


@pytest.mark.slow  # about 40 s: 25 postures x 300 solves and scipy's minimax
def test_worst_axis_miss_is_near_the_minimax_optimum(exo):
    """25 postures away from singularities, random SPD targets (eigenvalues log-uniform in
    100-3000 N/m, random axes), gravity demanded, 300 solves: the worst-axis miss is within
    1.2x (median) and 1.5x (p90) of scipy's minimax over the same box and envelope floor."""
    rng = np.random.default_rng(SEED)
    model, data = exo.model, exo.model.createData()
    ratios = []
    while len(ratios) < 25:
        q = rng.uniform(model.lowerPositionLimit, model.upperPositionLimit)
        allocator = ImpedanceAllocator(exo)
        translational = allocator.jacobian(q)[:3]
        singular_values = np.linalg.svd(translational, compute_uv=False)
        if singular_values[-1] < 0.15 * singular_values[0]:
            continue  # near a singularity
        axes = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        asked = (axes * 10 ** rng.uniform(2.0, math.log10(3000.0), size=3)) @ axes.T
        gravity = pin.computeGeneralizedGravity(model, data, q)[list(exo.v_indices)]
        target = ImpedanceTarget(cartesian_stiffness=asked, joint_torque=gravity)
        for _ in range(300):
            allocation = allocator.solve(q, target)
        assert allocation.status == "solved"
        use, s = allocator.settings.envelope_use, allocator.settings
        low = np.log(
            [
                max(laws.stiffness(a, s.pivot_min), laws.stiffness_for_torque(a, abs(t) / use))
                for a, t in zip(allocator.actuators, gravity.tolist(), strict=True)
            ]
        )
        high = np.log([laws.stiffness(a, s.pivot_max) for a in allocator.actuators])
        starts = [np.log(allocation.stiffness)] + [rng.uniform(low, high) for _ in range(4)]
        best = minimax_miss(translational, asked, low, high, starts)
        achieved = worst_axis_miss(asked, allocation.cartesian_stiffness)
        ratios.append(math.exp(achieved - best))
    # measured: median 1.02, p90 1.10, max 1.13 (before: median 4.7, p90 444)
    assert np.median(ratios) < 1.2
    assert np.percentile(ratios, 90) < 1.5


def test_isotropic_target_is_missed_symmetrically(exo):
    """Isotropic 500 N/m at the neutral posture: misses on both sides (one axis softer, one
    stiffer than asked), the worst within a factor 4, not the 11x of the compliance metric."""
    allocator = ImpedanceAllocator(exo)
    asked = 500.0 * np.eye(3)
    target = ImpedanceTarget(cartesian_stiffness=asked)
    for _ in range(300):
        allocation = allocator.solve(exo.neutral(), target)
    eigenvalues = np.linalg.eigvalsh(allocation.cartesian_stiffness)
    assert eigenvalues.min() < 500.0 < eigenvalues.max()
    assert worst_axis_miss(asked, allocation.cartesian_stiffness) < math.log(4.0)


def test_axis_misses_are_along_the_target_axes():
    """axis_misses: |ln(a^T K_x a / lambda)| on K_d's axes; zero target gives none."""
    axes = np.linalg.qr(np.random.default_rng(1).normal(size=(3, 3)))[0]
    asked = (axes * [100.0, 400.0, 1600.0]) @ axes.T
    achieved = (axes * [200.0, 400.0, 400.0]) @ axes.T
    np.testing.assert_allclose(
        axis_misses(asked, achieved), [math.log(2), 0.0, math.log(4)], atol=1e-12
    )
    assert worst_axis_miss(asked, achieved) == pytest.approx(math.log(4))
    assert axis_misses(np.zeros((3, 3)), achieved).size == 0


def _converged(exo, q, target, stiffness=None, solves=300, settings=None):
    allocator = ImpedanceAllocator(exo, settings)
    if stiffness is not None:
        allocator.reset(stiffness)
    for _ in range(solves):
        allocation = allocator.solve(q, target)
    return allocation.stiffness


def test_a_tiny_posture_change_moves_no_joint_stiffness(exo):
    """1e-12 rad posture changes (and 0) move no joint stiffness by more than 0.1 % after
    300 solves at the neutral posture (isotropic 500 N/m, gravity demanded)."""
    model, data = exo.model, exo.model.createData()
    q0 = exo.neutral()
    gravity = pin.computeGeneralizedGravity(model, data, q0)[list(exo.v_indices)]
    target = ImpedanceTarget(cartesian_stiffness=500.0 * np.eye(3), joint_torque=gravity)
    reference = _converged(exo, q0, target)
    for change in (1e-12, -1e-12):
        for joint in range(model.nq):
            q = q0.copy()
            q[joint] += change
            np.testing.assert_allclose(_converged(exo, q, target), reference, rtol=1e-3)


def test_softest_and_stiffest_starts_end_alike(exo):
    """300 solves from every pivot at 3 mm and at 59 mm end within 0.1 % of each other."""
    q = np.array([0.3, 0.5, 0.2, 1.0])
    target = ImpedanceTarget(cartesian_stiffness=np.diag([800.0, 300.0, 1500.0]))
    allocator = ImpedanceAllocator(exo)
    s = allocator.settings
    soft = [laws.stiffness(a, s.pivot_min) for a in allocator.actuators]
    stiff = [laws.stiffness(a, s.pivot_max) for a in allocator.actuators]
    np.testing.assert_allclose(
        _converged(exo, q, target, soft, 600), _converged(exo, q, target, stiff, 600), rtol=1e-3
    )


def test_measured_pivots_are_the_linearisation_point(exo):
    """solve(q, target, pivot) builds the rate box around the measured pivots, not the last
    command: the new pivot lies within one rate step of the measured one."""
    allocator = ImpedanceAllocator(exo)
    target = ImpedanceTarget(joint_stiffness=np.full(4, 5e4))
    for _ in range(5):
        allocator.solve(exo.neutral(), target)
    measured = np.full(4, 0.020)  # [m] the actuators lag far behind the command
    allocation = allocator.solve(exo.neutral(), target, pivot=measured)
    p = exo.actuator_params[0]
    step = p.stroke / p.stiffness_variation_time * allocator.settings.period
    assert np.all(np.abs(allocation.pivot - measured) <= step * (1 + 1e-9))
    with pytest.raises(Exception, match="pivot"):
        allocator.solve(exo.neutral(), target, pivot=np.full(4, -1.0))


def test_hybrid_split_is_capped_physically_and_completed_actively():
    """physical_part caps eigenvalues (same axes); active_part is K_d - K_x, split into a
    stiffening and a softening part (both PSD, orthogonal); softening_scale keeps a total
    positive semi-definite."""
    axes = np.linalg.qr(np.random.default_rng(2).normal(size=(3, 3)))[0]
    asked = (axes * [20.0, 1000.0, 1000.0]) @ axes.T
    physical = physical_part(asked, 300.0)
    np.testing.assert_allclose(np.linalg.eigvalsh(physical), [20.0, 300.0, 300.0])
    achieved = (axes * [30.0, 250.0, 1400.0]) @ axes.T
    active = active_part(asked, achieved)
    np.testing.assert_allclose(achieved + active, asked, atol=1e-9)
    stiffening, softening = stiffening_part(active), softening_part(active)
    np.testing.assert_allclose(np.sort(np.linalg.eigvalsh(stiffening)), [0, 0, 750.0], atol=1e-9)
    np.testing.assert_allclose(np.sort(np.linalg.eigvalsh(softening)), [0, 10.0, 400.0], atol=1e-9)
    np.testing.assert_allclose(stiffening - softening, active, atol=1e-9)
    assert softening_scale(achieved + stiffening, softening) == 1.0  # the total is K_d
    half = achieved + 0.5 * stiffening  # stiffening scaled down: softening must yield
    scale = softening_scale(half, 4.0 * softening)
    assert 0.0 < scale < 1.0
    assert np.linalg.eigvalsh(half - scale * 4.0 * softening).min() > -1e-9
    assert np.linalg.eigvalsh(half - 1.01 * scale * 4.0 * softening).min() < 0.0


@pytest.mark.slow  # the 10 s reaching demo
def test_reaching_demo_never_visits_the_rigid_end(exo):
    """The assist-reaching demo (10 s) keeps every joint below 1e4 N·m/rad."""
    sim = Simulator(exo, AssistReachingTask(), settings=SimSettings(progress=False))
    log = sim.run()
    assert float(log.stiffness.max()) < 1e4
    assert log.metrics["cartesian_stiffness_log_error_median"] <= math.log(4.0)


def test_damping_through_the_cuffs_delivers_what_the_cuff_passes():
    """through_cuffs: on a joint whose cuff is stiffer than its spring the arm receives the
    resolved damping (t(D') D' = D) when the cuff can pass it, else the most it passes
    (omega D' = K_c + K_q); a joint stiffer than its cuff keeps D; the result stays
    symmetric positive semi-definite."""
    from exo_vsa.allocation.damping import through_cuffs

    stiffness = np.diag([100.0, 100.0, 1000.0])  # [N·m/rad]
    cuffs = np.diag([400.0, 400.0, 70.0])  # [N·m/rad]
    mass = np.diag([0.5, 0.5, 0.09])  # [kg·m^2]
    damping = np.diag([1.0, 20.0, 5.0])  # [N·m·s/rad]
    damping[0, 1] = damping[1, 0] = 0.5
    raised = through_cuffs(damping, stiffness, cuffs, mass)
    k_q, k_c = np.diag(stiffness), np.diag(cuffs)
    omega = np.sqrt(k_q * k_c / (k_q + k_c) / np.diag(mass))
    delivered = k_c**2 * np.diag(raised) / ((k_c + k_q) ** 2 + (omega * np.diag(raised)) ** 2)
    assert delivered[0] == pytest.approx(1.0, rel=1e-9)
    assert np.diag(raised)[1] == pytest.approx((k_c[1] + k_q[1]) / omega[1], rel=1e-9)
    assert delivered[1] == pytest.approx(k_c[1] ** 2 / (2 * omega[1] * (k_c[1] + k_q[1])))
    assert delivered[1] < 20.0
    assert raised[2, 2] == pytest.approx(5.0)
    np.testing.assert_allclose(raised, raised.T)
    assert np.linalg.eigvalsh(raised).min() >= -1e-12


def test_cuff_damping_cap_bounds_each_link_and_keeps_the_matrix_passive(exo):
    """cap_damping: every D_ii <= DAMPED_FREQUENCY * I_ii of the exoskeleton's own links, D
    stays symmetric PSD, and a joint already under its cap keeps its damping."""
    from exo_vsa.allocation.damping import DAMPED_FREQUENCY, cap_damping, modal_damping
    from exo_vsa.sim.impedance import link_inertia

    coupling = exo.coupling
    q = exo.neutral()
    links = link_inertia(coupling, coupling.model.createData(), q)
    welded = pin.crba(exo.model, exo.model.createData(), q)
    damping = modal_damping(np.diag(np.full(4, 300.0)), 0.5 * (welded + welded.T), 0.5)
    capped = cap_damping(damping, links)
    assert np.all(np.diag(capped) <= DAMPED_FREQUENCY * np.diag(links) * (1 + 1e-12))
    assert np.allclose(capped, capped.T)
    assert np.linalg.eigvalsh(capped).min() >= -1e-12
    under = np.diag(damping) <= DAMPED_FREQUENCY * np.diag(links)
    assert under.any() and np.allclose(np.diag(capped)[under], np.diag(damping)[under])
    assert np.diag(links)[3] < 0.5 * welded[3, 3]  # the arm is most of the elbow's inertia


def _arm_mode_ratio(link, arm, joint, cuff, cuff_damping, damping):
    """Damping ratio of the lower (arm-on-cuff) mode of the lumped elbow: the exoskeleton link
    (inertia ``link`` [kg·m^2]) on its joint (``joint`` [N·m/rad], ``damping`` [N·m·s/rad] to
    ground) and the forearm (``arm``) strapped to it by the cuff (``cuff`` [N·m/rad],
    ``cuff_damping`` [N·m·s/rad]): eigenvalues of the first-order system, numpy only."""
    mass = np.diag([link, arm])
    stiffness = np.array([[joint + cuff, -cuff], [-cuff, cuff]])
    viscous = np.array([[damping + cuff_damping, -cuff_damping], [-cuff_damping, cuff_damping]])
    inverse = np.linalg.inv(mass)
    system = np.block([[np.zeros((2, 2)), np.eye(2)], [-inverse @ stiffness, -inverse @ viscous]])
    eigenvalues = np.linalg.eigvals(system)
    oscillating = eigenvalues[eigenvalues.imag > 1e-9]
    if oscillating.size == 0:
        return 1.0
    slowest = oscillating[np.argmin(np.abs(oscillating))]
    return float(-slowest.real / abs(slowest))


def _lumped_spasm_peak(link, arm, joint, cuff, cuff_damping, damping, spasm=15.0, h=2e-4):
    """Peak cuff torque [N·m] on the lumped elbow of :func:`_arm_mode_ratio` under the 15 N·m
    torque-source spasm of ``tests/test_rendering.py`` (50 ms rise, held 0.8 s) acting on the
    forearm, by backward Euler at ``h`` [s] (its numerical damping omega h / 2 is 0.002)."""
    mass = np.diag([link, arm])
    stiffness = np.array([[joint + cuff, -cuff], [-cuff, cuff]])
    viscous = np.array([[damping + cuff_damping, -cuff_damping], [-cuff_damping, cuff_damping]])
    solve = np.linalg.inv(mass / h**2 + viscous / h + stiffness)
    x = previous = np.zeros(2)
    peak = 0.0
    for k in range(int(1.0 / h)):
        t = k * h
        force = np.array([0.0, spasm * min(t / 0.05, 1.0) if t < 0.8 else 0.0])
        new = solve @ (force + mass @ (2.0 * x - previous) / h**2 + viscous @ x / h)
        rate = (new - x) / h
        peak = max(peak, abs(cuff * (new[1] - new[0]) + cuff_damping * (rate[1] - rate[0])))
        previous, x = x, new
    return peak


def test_no_joint_damping_reaches_the_cuffed_arm_mode(exo):
    """The passive bound of ``allocation.damping``, cross-checked on a lumped elbow built from
    Pinocchio's two-chain mass matrix and the cuffs' joint stiffness, over every joint damping
    D from 0 to 1000 N·m·s/rad with no bandwidth cap: at 1000 N·m/rad the arm-on-cuff mode's
    damping ratio stays below 0.3 (about 0.17 at best; the padding alone gives it
    ``omega tau / 2``, 0.14; 0.15 measured in ``tests/test_rendering.py``), while a compliant
    elbow (30 N·m/rad) can reach it; and at 120 N·m/rad the 15 N·m torque-source spasm's cuff
    torque peaks above 1.3x of the spasm at every D (about 1.5x at best, 1.69x at the cap of
    the rendered damping; 1.41x in the full simulator, whose shoulder adds damping)."""
    from exo_vsa.allocation.damping import DAMPED_FREQUENCY
    from exo_vsa.sim.cuffs import CuffParams
    from exo_vsa.sim.impedance import cuff_stiffness

    coupling = exo.coupling
    q = exo.neutral()
    full = pin.crba(coupling.model, coupling.model.createData(), coupling.full_q(q))
    link = full[coupling.exo_v[3], coupling.exo_v[3]]
    arm = full[coupling.arm_v[3], coupling.arm_v[3]]
    params = CuffParams()
    cuff = cuff_stiffness(coupling, coupling.model.createData(), q, params.pack()[:3])[3, 3]
    padding = cuff * params.damping_time
    assert 50.0 < cuff < 100.0 and arm > 4.0 * link  # about 72 N·m/rad; the forearm dominates
    dampings = np.concatenate([[0.0], np.logspace(-3.0, 3.0, 400)])

    def best(joint):
        return max(_arm_mode_ratio(link, arm, joint, cuff, padding, d) for d in dampings)

    series = 1000.0 * cuff / (1000.0 + cuff)
    padding_only = math.sqrt(series / arm) * params.damping_time / 2.0
    assert _arm_mode_ratio(link, arm, 1000.0, cuff, padding, 0.0) == pytest.approx(
        padding_only, rel=0.1
    )
    assert best(1000.0) < 0.3
    assert best(30.0) > 0.3
    peaks = [
        _lumped_spasm_peak(link, arm, 120.0, cuff, padding, d)
        for d in [0.0, DAMPED_FREQUENCY * link, *np.logspace(-1.0, 2.0, 16)]
    ]
    assert min(peaks) > 1.3 * 15.0
    assert peaks[1] < peaks[0]  # the capped damping helps, a little


def test_compiled_damping_update_is_the_public_composition(exo):
    """RenderedImpedance.update (one compiled call, ``sim.impedance.resolve_damping``) gives
    what the public functions compose to: ``joint_damping`` against the welded inertia, then
    ``through_cuffs`` with the cuffs' joint stiffness and ``cap_damping`` by the links' own
    inertia, over random postures and spring stiffnesses (to 1e-12 relative)."""
    from exo_vsa.allocation.damping import cap_damping, joint_damping, through_cuffs
    from exo_vsa.sim.cuffs import CuffParams
    from exo_vsa.sim.impedance import RenderedImpedance, cuff_stiffness, link_inertia

    coupling, params = exo.coupling, CuffParams()
    impedance = RenderedImpedance(exo, 0.0, 1e-3, 40.0, coupling, params)
    allocator = ImpedanceAllocator(exo)
    rng = np.random.default_rng(SEED)
    target = ImpedanceTarget(cartesian_stiffness=np.diag([600.0, 300.0, 900.0]))
    for _ in range(10):
        q = exo.neutral() + rng.uniform(-0.3, 0.3, size=4)
        allocation = allocator.solve(q, target)
        impedance.update(q, target, allocation)
        jacobian = allocator.jacobian(q)[:3]
        stiffness = np.diag(allocation.stiffness)
        mass = pin.crba(exo.model, exo.model.createData(), q)
        mass = 0.5 * (mass + mass.T)[np.ix_(exo.v_indices, exo.v_indices)]
        expected = joint_damping(target, stiffness, mass, jacobian)
        data = coupling.model.createData()
        cuffs = cuff_stiffness(coupling, data, q, params.pack()[:3])
        expected = through_cuffs(expected, stiffness, cuffs, mass)
        expected = cap_damping(expected, link_inertia(coupling, data, q))
        np.testing.assert_allclose(impedance.damping, expected, rtol=1e-12, atol=1e-15)
