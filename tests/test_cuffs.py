"""Tests of the arm's own chain and its cuffs (exo_vsa.robot.coupling, exo_vsa.sim.cuffs)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from exo_vsa.allocation import ImpedanceTarget
from exo_vsa.patients.model import NoPatient
from exo_vsa.patients.passive import PassiveArmParams
from exo_vsa.robot import Anthropometry, load_exoskeleton
from exo_vsa.robot.coupling import DONNING_Q
from exo_vsa.robot.misalignment import Misalignment
from exo_vsa.sim.cuffs import CuffBank, CuffLimits, CuffParams
from exo_vsa.sim.simulator import SimSettings, Simulator, simulate
from exo_vsa.tasks import TASKS, PassiveROMParams, PassiveROMTask, Task

RNG = np.random.default_rng(14)


def _exo(side="right", misalignment=None, gravity=True):
    body = Anthropometry(side=side, misalignment=misalignment or Misalignment())
    exo = load_exoskeleton(anthropometry=body)
    if not gravity:  # a world without gravity: the controller's models and the physical one
        for model in (exo.model, exo.arm_model, exo.coupling.model, exo.coupling.arm_chain):
            model.gravity = pin.Motion.Zero()
    return exo


def _postures(exo, count):
    lower, upper = exo.lower, exo.upper
    return [lower + (upper - lower) * RNG.random(4) for _ in range(count)]


@pytest.mark.parametrize("side", ["right", "left"])
def test_aligned_chains_coincide_at_every_posture(side):
    """Without misalignment each cuff sits on its skin patch whenever the joint angles agree."""
    coupling = _exo(side).coupling
    for q in _postures(_exo(side), 20):
        assert np.abs(coupling.cuff_error(coupling.full_q(q))).max() < 1e-12


def test_two_chains_split_the_welded_gravity():
    """Exoskeleton chain + arm chain gravity (Pinocchio) = the welded model's, joint by joint."""
    exo = _exo()
    c = exo.coupling
    data = c.model.createData()
    for q in _postures(exo, 10):
        g = pin.computeGeneralizedGravity(c.model, data, c.full_q(q))
        np.testing.assert_allclose(g[list(c.exo_v)] + g[list(c.arm_v)], exo.gravity(q), atol=1e-10)


def test_left_arm_mirrors_the_right():
    """The left model's cuff and hand frames are the right's mirrored in y at the same angles."""
    right, left = _exo("right").coupling, _exo("left").coupling
    for q in _postures(_exo(), 5):
        placements = []
        for c in (right, left):
            data = c.model.createData()
            pin.framesForwardKinematics(c.model, data, c.full_q(q))
            frames = (*c.exo_frames, *c.arm_frames, c.hand_frame_id, c.arm_hand_frame_id)
            placements.append(np.array([data.oMf[f].translation for f in frames]))
        np.testing.assert_allclose(placements[1], placements[0] * [1.0, -1.0, 1.0], atol=1e-12)


def test_misalignment_rests_at_donning_and_strains_elsewhere():
    """A 2 cm distal elbow offset: no strain at the donning posture; with the arm held at the
    exoskeleton's angles the forearm cuff is off by |(I - R(dtheta)) d| = 2 |d| sin(dtheta/2)."""
    d = 0.02
    c = _exo(misalignment=Misalignment(elbow=(0.0, 0.0, -d))).coupling
    assert np.abs(c.cuff_error(c.full_q(np.array(DONNING_Q)))).max() < 1e-12
    for elbow in (0.3, 1.0, 2.2):
        q = np.array([*DONNING_Q[:3], elbow])
        error = c.cuff_error(c.full_q(q))
        expected = 2.0 * d * abs(math.sin(0.5 * (elbow - DONNING_Q[3])))
        assert np.linalg.norm(error[1, :3]) == pytest.approx(expected, rel=1e-9)
        assert np.abs(error[0]).max() < 1e-12  # the upper arm cuff does not see the elbow


@pytest.mark.parametrize("side", ["right", "left"])
def test_cuff_torque_is_the_gradient_of_the_cuff_energy(side):
    """Joint torques of the cuff springs (v = 0) = -dV/dq by central differences of the cuffs'
    elastic energy, on both chains (rotational law first order in the angle: 1 % here)."""
    exo = _exo(side, Misalignment(elbow=(0.01, 0.0, -0.02), shoulder=(0.0, 0.01, 0.0)))
    c = exo.coupling
    params = CuffParams()
    bank = CuffBank(c.model, c.exo_frames, c.arm_frames, params)
    zero = np.zeros(c.model.nv)
    for q_exo in _postures(exo, 4):
        q = c.full_q(q_exo, q_exo + RNG.normal(0.0, 0.03, 4))
        tau = bank.evaluate(q, zero).copy()
        gradient = np.empty_like(tau)
        for r in range(len(q)):
            step = np.zeros_like(q)
            step[r] = 1e-6
            gradient[r] = (bank.energy(q + step, params) - bank.energy(q - step, params)) / 2e-6
        np.testing.assert_allclose(tau, -gradient, atol=0.01 * np.abs(tau).max() + 1e-9)


def test_cuff_wrenches_balance_on_the_two_chains():
    """The wrench on the arm and its reaction on the exoskeleton: a cuff does no net work at
    rest (the torques on the two chains are J_a^T W and -J_e^T W; at aligned chains they are
    equal and opposite joint by joint)."""
    c = _exo().coupling
    bank = CuffBank(c.model, c.exo_frames, c.arm_frames, CuffParams())
    q_exo = np.array(DONNING_Q)
    q = c.full_q(q_exo, q_exo + np.array([0.02, -0.01, 0.03, 0.02]))
    tau = bank.evaluate(q, np.zeros(c.model.nv))
    assert np.abs(tau).max() > 0.1
    # the same joint angles on both chains -> the same Jacobians up to the small offset
    np.testing.assert_allclose(tau[list(c.exo_v)], -tau[list(c.arm_v)], rtol=0.1, atol=0.05)


def test_stiffest_cuff_mode_is_well_inside_explicit_midpoint_stability():
    """omega_max h of the cuff springs against the two-chain mass matrix (exoskeleton links free,
    the worst case) stays below 0.25 at 1 ms at random postures: the explicit midpoint's growth
    (omega h)^4 / 8 per step is then < 5e-4, far below the padding's damping."""
    exo = _exo()
    c = exo.coupling
    k = CuffParams()
    data = c.model.createData()
    worst = 0.0
    for q_exo in [np.array(DONNING_Q), *_postures(exo, 8)]:
        q = c.full_q(q_exo)
        pin.computeJointJacobians(c.model, data, q)
        pin.updateFramePlacements(c.model, data)
        stiffness = np.zeros((c.model.nv, c.model.nv))
        for fe, fa in zip(c.exo_frames, c.arm_frames, strict=True):
            rel = pin.getFrameJacobian(
                c.model, data, fe, pin.LOCAL_WORLD_ALIGNED
            ) - pin.getFrameJacobian(c.model, data, fa, pin.LOCAL_WORLD_ALIGNED)
            rotation = data.oMf[fa].rotation
            k_rot = rotation @ np.diag([k.tilt_stiffness, k.tilt_stiffness, k.torsion_stiffness])
            k_cuff = np.zeros((6, 6))
            k_cuff[:3, :3] = k.translational_stiffness * np.eye(3)
            k_cuff[3:, 3:] = k_rot @ rotation.T
            stiffness += rel.T @ k_cuff @ rel
        mass = pin.crba(c.model, data, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        omega_sq = np.linalg.eigvals(np.linalg.solve(mass, stiffness)).real
        worst = max(worst, math.sqrt(max(omega_sq.max(), 0.0)))
    assert 10.0 < worst < 250.0  # omega_max [rad/s]: a real mode, not a stiff one
    assert worst * SimSettings().dt < 0.25


def test_limits_quasi_static_needs_half_a_second_transient_one_sample():
    """155 N on the upper arm for 0.6 s exceeds (150 N quasi-static), for 0.4 s does not; one
    sample above 300 N does; the forearm's own limits apply to the forearm."""
    limits, dt = CuffLimits(), 1e-3
    force = np.zeros((2000, 2))
    force[100:500, 0] = 155.0
    result = limits.check(("upper_arm", "forearm"), force, dt)
    assert not result["cuff_force_limit_exceeded"]
    assert result["cuff_force_peak_N"] == {"upper_arm": 155.0, "forearm": 0.0}
    force[100:700, 0] = 155.0
    assert limits.check(("upper_arm", "forearm"), force, dt)["cuff_force_limit_exceeded"]
    force[:, 0] = 0.0
    force[1000, 1] = 310.0  # below the forearm's 320 N transient, above the upper arm's
    assert not limits.check(("upper_arm", "forearm"), force, dt)["cuff_force_limit_exceeded"]
    force[1000, 1] = 321.0
    result = limits.check(("upper_arm", "forearm"), force, dt)
    assert result["cuff_force_limit_exceeded"] and result["cuff_transient_exceeded"]["forearm"]


def _elbow_rom():
    """Elbow 30 -> 120 deg in 1 s, the shoulder held at the donning posture."""
    start = (DONNING_Q[0], DONNING_Q[1], 0.0, math.radians(30.0))
    end = (DONNING_Q[0], DONNING_Q[1], 0.0, math.radians(120.0))
    return PassiveROMTask(params=PassiveROMParams(start=start, end=end, move_time=1.0))


def _planar_forearm_force(theta, offset, body, params, passive):
    """Hand computation: the quasi-static forearm cuff force of a distal elbow offset in the
    elbow's plane, without gravity. The exoskeleton is held rigid at elbow angle ``theta``; the
    arm's upper arm may turn by alpha about the shoulder (upper arm cuff at l/2, passive
    shoulder flexion stiffness) and its elbow to phi (passive elbow stiffness); both cuffs'
    translational and tilt springs. Minimise the energy over (alpha, phi) by Newton's method."""
    l_ua, l_fa = body.upper_arm_length, body.forearm_length
    c_u, c_f, theta_d = 0.5 * l_ua, 0.6 * l_fa, DONNING_Q[3]
    k_t, k_r = params.translational_stiffness, params.tilt_stiffness
    k_shoulder, k_elbow = passive.stiffness[1], passive.stiffness[3]

    def f(angle):
        return np.array([math.cos(angle), math.sin(angle)])

    def g(angle):
        return np.array([-math.sin(angle), math.cos(angle)])

    def rot(angle, vector):
        c, s = math.cos(angle), math.sin(angle)
        return np.array([c * vector[0] - s * vector[1], s * vector[0] + c * vector[1]])

    patch = np.array([offset, 0.0]) + c_f * f(theta_d)  # from the anatomical elbow, at donning
    patch_local = np.array([patch @ f(theta_d), patch @ g(theta_d)])
    exo_cuff = np.array([l_ua + offset, 0.0]) + c_f * f(theta)

    def arm_patch(x):
        alpha, phi = x
        local = np.array([l_ua, 0.0]) + patch_local[0] * f(phi) + patch_local[1] * g(phi)
        return rot(alpha, local)

    def energy(x):
        alpha, phi = x
        upper = np.array([c_u, 0.0]) - rot(alpha, np.array([c_u, 0.0]))
        fore = exo_cuff - arm_patch(x)
        return 0.5 * (
            k_t * (upper @ upper + fore @ fore)
            + k_r * (alpha**2 + (alpha + phi - theta) ** 2)
            + k_shoulder * alpha**2
            + k_elbow * (phi - theta) ** 2
        )

    x, h = np.array([0.0, theta]), 1e-5
    for _ in range(20):
        grad = np.array([(energy(x + e) - energy(x - e)) / (2 * h) for e in np.eye(2) * h])
        hess = np.array(
            [
                [
                    (energy(x + a + b) - energy(x + a - b) - energy(x - a + b) + energy(x - a - b))
                    / (4 * h * h)
                    for b in np.eye(2) * h
                ]
                for a in np.eye(2) * h
            ]
        )
        x = x - np.linalg.solve(hess, grad)
    return k_t * float(np.linalg.norm(exo_cuff - arm_patch(x)))


def test_elbow_misalignment_forces_grow_as_the_hand_computation_predicts():
    """Passive elbow range of motion without gravity at 0, 1 and 2 cm distal elbow offset: the
    forearm cuff force the offset adds is the planar quasi-static hand computation's (10 %;
    measured 14.8 vs 15.3 N at 1 cm, 32.3 vs 32.8 N at 2 cm, at 30 deg elbow, 60 deg from the
    donning posture; an arm pinned at the exoskeleton's angles would feel 30 and 60 N), and
    grows with the offset as that computation does."""
    results = {}
    for offset in (0.0, 0.01, 0.02):
        exo = _exo(misalignment=Misalignment(elbow=(0.0, 0.0, -offset)), gravity=False)
        log = simulate(exo, _elbow_rom(), duration=1.3, settings=SimSettings(progress=False))
        assert log.metrics["error"] is None
        results[offset] = log
    body, params, passive = Anthropometry(), CuffParams(), PassiveArmParams()
    added, hand = {}, {}
    for offset in (0.01, 0.02):
        delta = results[offset].cuff_force[:, 1] - results[0.0].cuff_force[:, 1]
        added[offset] = float(np.linalg.norm(delta, axis=1).max())
        elbow = results[offset].q[:, 3]
        hand[offset] = max(
            _planar_forearm_force(theta, offset, body, params, passive) for theta in elbow[::50]
        )
        assert added[offset] == pytest.approx(hand[offset], rel=0.1)
    # it grows with the offset as the hand computation does (slightly faster than linearly:
    # the patch's lever changes with the offset)
    assert added[0.02] > 1.8 * added[0.01]
    assert added[0.02] / added[0.01] == pytest.approx(hand[0.02] / hand[0.01], rel=0.05)
    assert added[0.02] > 5.0  # newtons: a real force, not noise


def test_aligned_cuffs_reproduce_the_welded_arm():
    """Zero misalignment against the welded model, passive range of motion (the default 3 s
    stroke, 2.5 s of it): the exoskeleton's joints within 1 deg, the hand within the largest
    cuff deflection F/K_t, and past the start-up transient (1 s: both models ring as the
    allocator takes over) the interaction torque's 100 ms means within 2 m_arm g F/K_t in RMS
    (the arm's gravity torque over that deflection, twice; 0.6 N·m) and twice that at worst,
    the gravity-support fraction within 0.02."""
    exo = _exo()
    cuffs = simulate(exo, PassiveROMTask(), duration=2.5, settings=SimSettings(progress=False))
    welded = simulate(
        exo, PassiveROMTask(), duration=2.5, settings=SimSettings(cuffs=False, progress=False)
    )
    force = np.linalg.norm(cuffs.cuff_force, axis=2).max()
    deflection = force / CuffParams().translational_stiffness
    assert np.degrees(np.abs(cuffs.q - welded.q).max()) < 1.0
    assert np.abs(cuffs.hand_position - welded.hand_position).max() < deflection

    def means(log):
        return log.interaction_torque[1000:2500].reshape(-1, 100, 4).mean(axis=1)

    bound = 2.0 * exo.patient.arm_mass * 9.81 * deflection
    difference = means(cuffs) - means(welded)
    assert np.sqrt(np.mean(difference**2)) < bound
    # worst window: 0.9 N·m as the stroke accelerates before the gears' backlash (issue 13),
    # 1.9 N·m with it (the dead zone delays the welded and the strapped arm differently)
    assert np.abs(difference).max() < 4.0 * bound
    assert cuffs.metrics["gravity_support_fraction"] == pytest.approx(
        welded.metrics["gravity_support_fraction"], abs=0.02
    )


class Free(Task):
    """No stiffness, no torque: with the actuators removed the chains swing freely."""

    name = "free"

    def __init__(self, q0):
        self.q0 = np.asarray(q0, float)

    def setup(self, exo, duration, dt):
        super().setup(exo, duration, dt)
        return self.q0.copy()

    def target(self, t, q, v):
        return ImpedanceTarget()

    def command(self, t, q, v):
        return q.copy(), np.zeros(4)


def _energies(c, bank, params, log):
    """Kinetic and total (kinetic + gravity + cuff) energy of the two chains [J], per sample."""
    model, data = c.model, c.model.createData()
    kinetic, total = [], []
    for q_e, q_a, v_e, v_a in zip(log.q, log.arm_q, log.v, log.arm_v, strict=True):
        q, v = c.full_q(q_e, q_a), np.zeros(model.nv)
        v[list(c.exo_v)], v[list(c.arm_v)] = v_e, v_a
        kinetic.append(pin.computeKineticEnergy(model, data, q, v))
        total.append(
            kinetic[-1] + pin.computePotentialEnergy(model, data, q) + bank.energy(q, params)
        )
    return np.array(kinetic), np.array(total)


def test_energy_balance_with_the_cuff_springs():
    """Actuators, stops and patient off, undamped cuffs, 2 cm elbow offset: the two chains swing
    under gravity and the cuff springs; kinetic + gravity + cuff energy stays within 1e-4 of
    the peak kinetic energy over 0.5 s (measured 3.5e-5 at 1 ms), and halving dt shrinks the
    drift (measured: halves it)."""
    exo = _exo(misalignment=Misalignment(elbow=(0.0, 0.0, -0.02)))
    c = exo.coupling
    params = CuffParams(damping_time=0.0)
    bank = CuffBank(c.model, c.exo_frames, c.arm_frames, params)
    drift = {}
    for dt in (1e-3, 5e-4):
        settings = SimSettings(dt=dt, actuators=False, limits=False, cuff=params, progress=False)
        sim = Simulator(exo, Free([0.3, 0.4, 0.2, 0.5]), NoPatient(), settings, duration=0.5)
        log = sim.run(0.5)
        kinetic, energy = _energies(c, bank, params, log)
        peak = float(kinetic.max())
        assert peak > 0.5  # it really swings [J]
        drift[dt] = float(np.abs(energy - energy[0]).max()) / peak
    assert drift[1e-3] < 1e-4
    assert drift[5e-4] < 0.7 * drift[1e-3]


@pytest.mark.parametrize("side", ["right", "left"])
@pytest.mark.parametrize("name", sorted(TASKS))
def test_every_task_runs_on_both_arms_and_reports_cuff_forces(name, side):
    """Each task, each arm, 0.3 s: no error, a finite peak force per cuff, the limit flag, the
    torque share in [0, 1]."""
    exo = _exo(side)
    log = simulate(exo, TASKS[name](), duration=0.3, settings=SimSettings(progress=False))
    m = log.metrics
    assert m["error"] is None
    assert set(m["cuff_force_peak_N"]) == {"upper_arm", "forearm"}
    assert all(math.isfinite(v) and v >= 0.0 for v in m["cuff_force_peak_N"].values())
    assert isinstance(m["cuff_force_limit_exceeded"], bool)
    assert 0.0 <= m["torque_share"] <= 1.0


def test_fit_command_writes_the_misaligned_two_chain_model(tmp_path):
    """``exo-vsa fit --side left --misalignment elbow=...`` writes the welded controller's
    model and the physical two-chain model; the latter passes the URDF guard, has both chains
    and its cuffs at rest at the donning posture."""
    from exo_vsa.cli import main
    from exo_vsa.robot.urdf_guard import check_urdf

    out = tmp_path / "fitted.urdf"
    assert (
        main(["fit", "--side", "left", "--misalignment", "elbow=0,0,-0.02", "--out", str(out)]) == 0
    )
    assert out.is_file()
    text = (tmp_path / "fitted.coupled.urdf").read_text()
    check_urdf(text)
    model = pin.buildModelFromXML(text)
    assert model.nq == 8 and model.existFrame("arm_forearm_cuff")
    reference = _exo("left", Misalignment(elbow=(0.0, 0.0, -0.02))).coupling
    assert text == reference.xml


def test_misalignment_spec_and_refusals():
    """The command line's form parses into the record; unknown fields and huge offsets are
    refused by name."""
    from exo_vsa.exceptions import ParameterError

    m = Misalignment.parse("elbow=0,0,-0.02; shoulder_tilt=0,0.05,0")
    assert m.elbow == (0.0, 0.0, -0.02) and m.shoulder_tilt == (0.0, 0.05, 0.0)
    assert Misalignment().is_zero and not m.is_zero
    with pytest.raises(ParameterError, match="wrist"):
        Misalignment.parse("wrist=0,0,0")
    with pytest.raises(ParameterError, match="elbow"):
        Misalignment(elbow=(0.0, 0.0, 0.5))


def test_a_static_hold_that_carries_the_arm_reads_as_full_gravity_support():
    """The exoskeleton holds the passive arm (no muscle torque) still at its neutral posture:
    gravity-support fraction 1 (2 %) and torque share 1, where the assistance ratio, built from
    work, has nothing to measure."""

    class Hold(Task):
        name = "hold"

        def setup(self, exo, duration, dt):
            self.q0 = super().setup(exo, duration, dt)
            return self.q0.copy()

        def target(self, t, q, v):
            return ImpedanceTarget(
                joint_stiffness=np.full(4, 500.0), joint_torque=self.exo.gravity(q)
            )

        def command(self, t, q, v):
            return self.q0, self.exo.gravity(q)

    log = simulate(_exo(), Hold(), 1.0, NoPatient(), SimSettings(progress=False))
    assert log.metrics["gravity_support_fraction"] == pytest.approx(1.0, abs=0.02)
    assert log.metrics["torque_share"] == 1.0
