"""Tests of exo_vsa.actuator.dynamics: signs, conservation, hard stop, rigid mode, convergence."""

import math

import pytest

from exo_vsa.actuator import vsm
from exo_vsa.actuator.controller import CascadePI
from exo_vsa.actuator.dynamics import DSOVSA, DynamicsParams, series_stiffness
from exo_vsa.actuator.motor import m1_dt50, m2_ec60
from exo_vsa.actuator.params import DSOVSAParams
from exo_vsa.exceptions import ParameterError
from exo_vsa.experiments.harness import run

P = DSOVSAParams()


def angle(pivot):
    return math.acos(1.0 - pivot / P.internal_gear_radius)


def lossless():
    """Dynamics with every friction and damping set to zero."""
    from dataclasses import replace

    m1 = m1_dt50()
    # M2 rotor inertia = 2 x M1's zeroes the pos-pivot inertia coupling (J1 n1^2 r/R = J2 n2^2),
    # so the pivot stays put and the elastic energy is a function of theta_pos alone
    m2 = replace(m2_ec60(), rotor_inertia=2.0 * m1.rotor_inertia)
    return DynamicsParams(motor_1=m1, motor_2=m2).without_dissipation().without_losses()


#: The model without issue 13's losses and limits (gears, backlash, voltage).
IDEAL = DynamicsParams().without_losses()


def test_spring_torque_sign_and_law():
    """Torque on the link = -k (q_out - theta_pos), k the law (series structure) at 30 mm."""
    act = DSOVSA(dynamics=IDEAL)
    state = [0.0, angle(0.030), 0.0, 0.0]
    torque = act.spring_torque(state, 0.1, 0.0)
    assert torque < 0.0
    assert -torque / 0.1 == pytest.approx(float(vsm.stiffness(P, 0.030)), rel=2e-3)
    assert act.stiffness(state) == pytest.approx(series_stiffness(P, act.dynamics, 0.030))
    assert act.pivot(state) == pytest.approx(0.030)
    assert act.theta_pos(state) == 0.0


def spring_energy(act, state, q_out):
    """Elastic energy 1/2 k(l_s) theta_tau^2 [J] of a state (no backlash)."""
    return 0.5 * act.stiffness(state) * (q_out - state[0]) ** 2


def kinetic_energy(act, state):
    """Kinetic energy 1/2 qdot^T M qdot [J] of (theta_pos, theta_pivot)."""
    (a, b), (_, c) = act.mass_matrix
    return 0.5 * (a * state[2] ** 2 + 2 * b * state[2] * state[3] + c * state[3] ** 2)


@pytest.mark.parametrize("pivot", [0.010, 0.030, 0.045, 0.055])
def test_pivot_back_drive_is_the_energy_gradient(pivot):
    """At rest with zero currents the spring pushes the pivot with -dE/dtheta_pivot (a
    central finite difference of the spring energy), toward soft."""
    act = DSOVSA(dynamics=IDEAL)
    state, q_out = [0.0, angle(pivot), 0.0, 0.0], 0.05
    state_dot, torque, _ = act.derivative(state, 0.0, 0.0, q_out, 0.0)
    (a, b), (_, c) = act.mass_matrix
    force_pos = a * state_dot[2] + b * state_dot[3]
    force_pivot = b * state_dot[2] + c * state_dot[3]
    assert force_pos == pytest.approx(-torque)  # reaction of the link torque
    h = 1e-6
    hi, lo = list(state), list(state)
    hi[1] += h
    lo[1] -= h
    gradient = (spring_energy(act, hi, q_out) - spring_energy(act, lo, q_out)) / (2 * h)
    assert force_pivot == pytest.approx(-gradient, rel=1e-5)
    assert force_pivot < 0.0


def test_pivot_back_drive_at_the_envelope():
    """At 40-45 mm and the deflection envelope the back-drive is 6.2-6.8 N·m (issue 13: 5.7-7.5),
    3-4x the pivot's Coulomb friction."""
    act = DSOVSA(dynamics=IDEAL)
    forces = []
    for pivot in (0.040, 0.045):
        state = [0.0, angle(pivot), 0.0, 0.0]
        deflection = float(vsm.max_deflection(P, pivot))
        rates = act.derivative(state, 0.0, 0.0, deflection, 0.0)[0]
        (_, b), (_, c) = act.mass_matrix
        forces.append(-(b * rates[2] + c * rates[3]))
    assert min(forces) > 5.0 and max(forces) < 8.0


def test_energy_conserved_without_losses():
    """Lossless, zero currents, output held, pivot free: kinetic + elastic energy (the spring
    energy at the moving pivot) is conserved to the integrator's precision over the
    deflection oscillation and the pivot motion the load drives."""
    act = DSOVSA(dynamics=lossless(), state=[0.0, angle(0.040), 0.0, -2.0])
    q_out = 0.05

    def energy():
        return kinetic_energy(act, act.state) + spring_energy(act, act.state, q_out)

    start = energy()
    pivots = []
    for _ in range(300):
        act.step(1e-3, 0.0, 0.0, q_out)
        pivots.append(act.pivot(act.state))
        assert energy() == pytest.approx(start, rel=1e-6)
    assert max(pivots) - min(pivots) > 0.005  # the pivot did travel


def test_motor_work_equals_energy_change():
    """Lossless, constant currents, output held: the motors' work tau_r dtheta_r +
    tau_s dtheta_s equals the change of kinetic + elastic energy (pivot and deflection
    moving)."""
    dynamics = lossless()
    act = DSOVSA(dynamics=dynamics, state=[0.0, angle(0.035), 0.0, 0.0])
    q_out, i1, i2 = 0.02, 0.3, -0.2
    rho = P.sun_radius / P.ring_radius
    tau_ring = P.ratio_ring * dynamics.motor_1.torque_constant * i1
    tau_sun = P.ratio_sun * dynamics.motor_2.torque_constant * i2
    start = list(act.state)
    energy_start = kinetic_energy(act, start) + spring_energy(act, start, q_out)
    for _ in range(200):
        act.step(1e-3, i1, i2, q_out)
    end = act.state
    energy_end = kinetic_energy(act, end) + spring_energy(act, end, q_out)
    ring = (end[0] - start[0]) + rho * (end[1] - start[1])
    sun = (end[0] - start[0]) - (end[1] - start[1])
    work = tau_ring * ring + tau_sun * sun
    assert abs(end[1] - start[1]) > 0.02 and abs(end[0] - start[0]) > 1e-3
    assert energy_end - energy_start == pytest.approx(work, rel=1e-6)


def test_hard_stop_is_stiff_damped_contact():
    """Beyond max deflection a contact adds stiffness (continuous at onset) and is flagged."""
    act = DSOVSA(dynamics=IDEAL)
    pivot = 0.040
    state = [0.0, angle(pivot), 0.0, 0.0]
    limit = float(vsm.max_deflection(P, pivot)) * (1.0 + act.stiffness(state) / 1e5)
    below = act.spring_torque(state, 0.999 * limit, 0.0)
    assert not act.in_contact(state, 0.999 * limit)
    assert act.in_contact(state, 1.001 * limit)
    at = act.spring_torque(state, limit, 0.0)
    beyond = act.spring_torque(state, limit + 1e-3, 0.0)
    assert at == pytest.approx(below / 0.999, rel=1e-6)
    extra = (beyond - at) - (at - below) * 1e-3 / (0.001 * limit)
    assert extra == pytest.approx(-act.dynamics.stop_stiffness * 1e-3, rel=1e-2)
    _, _, contact = act.derivative(state, 0.0, 0.0, 1.01 * limit, 0.0)
    assert contact
    # damped: the contact torque depends on the approach rate
    assert act.spring_torque(state, 1.01 * limit, 1.0) < act.spring_torque(state, 1.01 * limit, 0.0)


def test_spring_gradient_matches_finite_differences():
    """spring_gradient = -d torque / d q_out and -d torque / d v_out, in and out of contact."""
    act = DSOVSA()
    state = [0.0, angle(0.040), 0.0, 0.0]
    for q_out in (0.05, 0.25):
        h = 1e-7
        slope = -(
            act.spring_torque(state, q_out + h, 0.0) - act.spring_torque(state, q_out - h, 0.0)
        )
        damping = -(act.spring_torque(state, q_out, 1e-3) - act.spring_torque(state, q_out, 0.0))
        k, c = act.spring_gradient(state, q_out)
        assert slope / (2 * h) == pytest.approx(k, rel=1e-5)
        assert damping / 1e-3 == pytest.approx(c, rel=1e-6)


def test_rigid_mode_is_structural_stiffness():
    """At l_t the lever locks the link to theta_pos through k_struct; no hard stop there."""
    act = DSOVSA(dynamics=IDEAL)
    state = [0.0, math.pi, 0.0, 0.0]
    assert act.pivot(state) == pytest.approx(P.stroke)
    assert act.stiffness(state) == pytest.approx(act.dynamics.structural_stiffness)
    assert act.spring_torque(state, 1e-3, 0.0) == pytest.approx(-1e-3 * 1e5, rel=1e-3)
    assert not act.in_contact(state, 0.1)


def test_pivot_travel_end_pushes_back():
    """Past theta_pivot = pi the travel stop decelerates the pivot."""
    act = DSOVSA(state=[0.0, math.pi + 0.01, 0.0, 0.0])
    state_dot, _, _ = act.derivative(act.state, 0.0, 0.0, 0.0, 0.0)
    (_, b), (_, c) = act.mass_matrix
    assert b * state_dot[2] + c * state_dot[3] < 0.0


def test_step_rejects_bad_dt():
    """dt must be positive and finite; a state must be 4 finite floats."""
    with pytest.raises(ParameterError, match="state"):
        DSOVSA(state=[0.0, math.nan, 0.0, 0.0])
    with pytest.raises(ParameterError, match="pivot_friction"):
        DynamicsParams(pivot_friction=-1.0)
    with pytest.raises(ParameterError, match="dt"):
        DSOVSA().step(0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ParameterError, match="pivot"):
        series_stiffness(P, DynamicsParams(), 0.07)


@pytest.mark.parametrize("pivot", [0.0, 0.030, 0.045, 0.059, 0.060])
def test_open_loop_time_step_convergence(pivot):
    """Constant currents, output held off-centre: halving dt changes the 1 s response < 1 %
    (without the backlash: its impacts at the stiff end are not smooth)."""
    responses = []
    for dt in (1e-3, 5e-4):
        act = DSOVSA(dynamics=IDEAL, state=[0.0, angle(pivot), 0.0, 0.0])
        act.max_substep = dt
        torques = []
        for _ in range(int(round(1.0 / dt))):
            torques.append(act.step(dt, 0.3, 0.2, 1e-3)[0])
        responses.append((act.state[0], torques[-1], act.state[1]))
    (pos_a, torque_a, piv_a), (pos_b, torque_b, piv_b) = responses
    assert abs(pos_a - pos_b) <= 0.01 * max(abs(pos_b), 1e-9)
    assert abs(torque_a - torque_b) <= 0.01 * max(abs(torque_b), 1e-6)
    assert abs(piv_a - piv_b) <= 0.01 * max(abs(piv_b), 1e-9)


@pytest.mark.parametrize(
    ("pivot", "resolution"), [(0.030, None), (0.045, None), (0.060, 0.0), (0.059, 0.0)]
)
def test_closed_loop_time_step_convergence(pivot, resolution):
    """Closed-loop 7 N·m step: plant substeps 1 ms vs 0.5 ms change the 1 s response < 1 %.

    At the stiff end the encoders' limit cycle (1 count = 1.5 N·m there) is not a property of
    the integrator, so those cases use ideal sensors."""
    import numpy as np

    stiffness = math.inf if pivot >= P.stroke else series_stiffness(P, DynamicsParams(), pivot)
    traces = []
    for h in (1e-3, 5e-4):
        act = DSOVSA(state=[0.0, angle(pivot), 0.0, 0.0])
        act.max_substep = h
        traces.append(
            run(
                act,
                CascadePI(),
                lambda t, s=stiffness: (s, 7.0 if t > 0.1 else 0.0, 0.0),
                1.0,
                resolution=resolution,
            )
        )
    difference = np.abs(traces[0].torque - traces[1].torque)
    scale = np.abs(traces[1].torque).max()
    assert np.sqrt(np.mean(difference**2)) < 0.01 * scale


def _generalised_drive(act, rate_pos, current_1, current_2):
    """``(Q_pos, Q_pivot)`` [N·m] of the drives at a rate, output following (no spring)."""
    state = [0.0, angle(0.030), rate_pos, 0.0]
    rates = act.derivative(state, current_1, current_2, 0.0 + 0.0, rate_pos)[0]
    (a, b), (_, c) = act.mass_matrix
    return a * rates[2] + b * rates[3], b * rates[2] + c * rates[3]


def frictionless(dynamics):
    """Every friction and damping off, the issue-13 losses kept as given."""
    return dynamics.without_dissipation()


def test_output_power_is_bounded_by_the_rated_motor_power():
    """Full current at constant stiffness: the drive power at the output never exceeds the
    motors' 150 W + 80 W (without the voltage limit it reaches 249 W at 4.3 rad/s)."""
    limited = DSOVSA(dynamics=frictionless(replace_efficiency(DynamicsParams(), 1.0)))
    ideal = DSOVSA(dynamics=frictionless(DynamicsParams().without_losses()))
    powers = []
    for k in range(1, 46):
        rate = 0.1 * k  # [rad/s] up to the nominal 4.5 rad/s
        powers.append(rate * _generalised_drive(limited, rate, -100.0, 100.0)[0])
    assert max(powers) <= 230.0 + 1e-6
    assert max(powers) > 200.0
    assert 4.3 * _generalised_drive(ideal, 4.3, -100.0, 100.0)[0] > 235.0  # 55.7 N·m


def replace_efficiency(dynamics, efficiency):
    from dataclasses import replace

    return replace(dynamics, gear_efficiency=efficiency)


def test_gear_efficiency_at_steady_drive():
    """Driving at a steady rate, the power reaching the carrier is 97.8 % of the motors'
    electrical-to-mechanical power (frictionless otherwise)."""
    dynamics = frictionless(DynamicsParams())
    act = DSOVSA(dynamics=dynamics)
    rate, i1, i2 = -2.0, 1.0, -0.5  # motoring: k_t i omega > 0 for both
    q_pos, _ = _generalised_drive(act, rate, i1, i2)
    omega_1, omega_2 = P.ratio_ring * rate, P.ratio_sun * rate
    motor = (
        dynamics.motor_1.torque_constant * i1 * omega_1
        + dynamics.motor_2.torque_constant * i2 * omega_2
    )
    assert motor > 0.0
    assert q_pos * rate / motor == pytest.approx(0.978, rel=1e-6)


def test_backlash_is_a_dead_zone():
    """The spring sees the deflection minus half the clearance: no torque inside it, the
    spring's slope outside, offset by half the clearance (Nordin & Gutman)."""
    act = DSOVSA()
    half = 0.5 * act.dynamics.backlash
    state = [0.0, angle(0.045), 0.0, 0.0]
    k = act.stiffness(state)
    assert act.spring_torque(state, 0.9 * half, 0.0) == 0.0
    assert act.spring_torque(state, -0.9 * half, 0.0) == 0.0
    assert act.spring_torque(state, 0.01, 0.0) == pytest.approx(-k * (0.01 - half), rel=1e-9)
    assert act.spring_torque(state, -0.01, 0.0) == pytest.approx(k * (0.01 - half), rel=1e-9)
    assert DSOVSA(dynamics=IDEAL).spring_torque(state, 0.9 * half, 0.0) < 0.0


@pytest.mark.parametrize("pivot", [0.030, 0.045, 0.055])
@pytest.mark.parametrize("torque", [-6.0, 0.0, 7.0])  # inside the 30 mm envelope
def test_holding_state_is_a_static_equilibrium(pivot, torque):
    """kernels.holding_state (theta_pos and currents for a torque at rest: dead zone, pivot
    back-drive, drive statics) leaves both coordinates unaccelerated and delivers the torque."""
    from exo_vsa.actuator import kernels

    act = DSOVSA()
    theta = angle(pivot)
    q_out = 0.1
    theta_pos, i1, i2 = kernels.holding_state(act.constants, torque, q_out, theta)
    state = [theta_pos, theta, 0.0, 0.0]
    rates, delivered, _ = act.derivative(state, i1, i2, q_out, 0.0)
    assert delivered == pytest.approx(torque, abs=1e-9)
    assert abs(rates[2]) < 1e-9 and abs(rates[3]) < 1e-9
