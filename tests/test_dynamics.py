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

    m1 = replace(m1_dt50(), viscous_friction=0.0, coulomb_friction=0.0)
    # M2 rotor inertia = 2 x M1's zeroes the pos-pivot inertia coupling (J1 n1^2 r/R = J2 n2^2),
    # so the pivot stays put and the elastic energy is a function of theta_pos alone
    m2 = replace(
        m2_ec60(), rotor_inertia=2.0 * m1.rotor_inertia, viscous_friction=0.0, coulomb_friction=0.0
    )
    return DynamicsParams(
        motor_1=m1,
        motor_2=m2,
        deflection_damping=0.0,
        pivot_friction=0.0,
        pivot_viscous=0.0,
        stop_damping=0.0,
        damping_time=0.0,
    )


def test_spring_torque_sign_and_law():
    """Torque on the link = -k (q_out - theta_pos), k the law (series structure) at 30 mm."""
    act = DSOVSA()
    state = [0.0, angle(0.030), 0.0, 0.0]
    torque = act.spring_torque(state, 0.1, 0.0)
    assert torque < 0.0
    assert -torque / 0.1 == pytest.approx(float(vsm.stiffness(P, 0.030)), rel=2e-3)
    assert act.stiffness(state) == pytest.approx(series_stiffness(P, act.dynamics, 0.030))
    assert act.pivot(state) == pytest.approx(0.030)
    assert act.theta_pos(state) == 0.0


def test_pivot_not_back_driven():
    """At rest with zero currents the spring exerts no generalised force on theta_pivot."""
    act = DSOVSA()
    state = [0.0, angle(0.045), 0.0, 0.0]
    state_dot, torque, _ = act.derivative(state, 0.0, 0.0, 0.05, 0.0)
    (a, b), (_, c) = act.mass_matrix
    force_pos = a * state_dot[2] + b * state_dot[3]
    force_pivot = b * state_dot[2] + c * state_dot[3]
    assert force_pos == pytest.approx(-torque)  # reaction of the link torque
    assert abs(force_pivot) < 1e-9


def test_energy_conserved_without_losses():
    """Lossless, zero currents, output held: kinetic + elastic energy is constant."""
    act = DSOVSA(dynamics=lossless(), state=[0.0, angle(0.040), 0.0, 0.0])
    k = act.stiffness(act.state)
    q_out = 0.05

    def energy():
        s = act.state
        (a, b), (_, c) = act.mass_matrix
        kinetic = 0.5 * (a * s[2] ** 2 + 2 * b * s[2] * s[3] + c * s[3] ** 2)
        return kinetic + 0.5 * k * (q_out - s[0]) ** 2

    start = energy()
    for _ in range(500):
        act.step(1e-3, 0.0, 0.0, q_out)
    assert energy() == pytest.approx(start, rel=1e-4)
    assert act.pivot(act.state) == pytest.approx(0.040, abs=1e-9)


def test_hard_stop_is_stiff_damped_contact():
    """Beyond max deflection a contact adds stiffness (continuous at onset) and is flagged."""
    act = DSOVSA()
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
    act = DSOVSA()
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
    """Constant currents, output held off-centre: halving dt changes the 1 s response < 1 %."""
    responses = []
    for dt in (1e-3, 5e-4):
        act = DSOVSA(state=[0.0, angle(pivot), 0.0, 0.0])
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
