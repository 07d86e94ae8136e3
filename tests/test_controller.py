"""Tests of exo_vsa.actuator.controller: allocation, decoupling, settling, modes, bad commands."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exo_vsa.actuator import dtm, kernels, vsm
from exo_vsa.actuator.controller import CascadeGains, CascadePI
from exo_vsa.actuator.dynamics import DSOVSA, DynamicsParams, series_stiffness
from exo_vsa.actuator.params import DSOVSAParams
from exo_vsa.exceptions import CommandError, ParameterError
from exo_vsa.experiments.harness import run

P = DSOVSAParams()
D = DynamicsParams()
#: Without issue 13's losses and limits (gear losses, backlash, voltage limits).
IDEAL = D.without_losses()


def angle(pivot):
    return math.acos(1.0 - pivot / P.internal_gear_radius)


def at(pivot, dynamics=D):
    return DSOVSA(dynamics=dynamics, state=[0.0, angle(pivot), 0.0, 0.0])


def k(pivot):
    return series_stiffness(P, D, pivot)


def exact_measurements(act):
    phi_1, phi_2 = act.motor_angles(act.state)
    return phi_1, phi_2


def test_pure_stiffness_command_moves_both_motors_not_theta_pos():
    """A stiffness change allocates rates that move both motors and leave theta_pos still."""
    act = at(0.030)
    controller = CascadePI()
    phi_1, phi_2 = exact_measurements(act)
    controller.update(k(0.045), 0.0, phi_1, phi_2, 0.0, 0.0)
    _, rate_pivot, w1, w2 = controller.rate_references
    assert rate_pivot > 0.0 and abs(w1) > 1.0 and abs(w2) > 1.0
    pos_rate, pivot_rate = dtm.outputs(P, w1 / P.ratio_ring, w2 / P.ratio_sun)
    assert abs(pos_rate) * 1.0 < 1e-6  # over a whole second of this reference
    assert pivot_rate == pytest.approx(rate_pivot)
    # and in closed loop the internal gear stays put while the pivot travels
    trace = run(at(0.030), CascadePI(), lambda t: (k(0.045), 0.0, 0.0), 1.0)
    assert np.abs(trace.theta_pos).max() < 1e-4
    assert trace.pivot[-1] == pytest.approx(0.045, abs=5e-5)


@given(
    pivot=st.floats(0.001, 0.059),
    target=st.floats(0.0, 0.059),
    torque=st.floats(-5.0, 5.0),
    v_out=st.floats(-2.0, 2.0),
)
@settings(max_examples=60, deadline=None)
def test_allocation_inverts_the_dtm(pivot, target, torque, v_out):
    """For any command the motor rate references map back (forward DTM) to the outer loops'
    (thetadot_pos,d, thetadot_pivot,d), and without a torque error thetadot_pos,d = v_out."""
    act = at(pivot)
    controller = CascadePI()
    phi_1, phi_2 = exact_measurements(act)
    _, _, status = controller.update(k(target), 0.0, phi_1, phi_2, 0.0, v_out)
    pos_d, pivot_d, w1, w2 = controller.rate_references
    pos_rate, pivot_rate = dtm.outputs(P, w1 / P.ratio_ring, w2 / P.ratio_sun)
    assert pos_rate == pytest.approx(pos_d, abs=1e-9)
    assert pivot_rate == pytest.approx(pivot_d, abs=1e-9)
    if not status.speed_saturated:
        assert pos_d == pytest.approx(v_out, abs=1e-9)
    controller.update(k(target), torque, phi_1, phi_2, 0.0, v_out)
    pos_d, pivot_d, w1, w2 = controller.rate_references
    pos_rate, pivot_rate = dtm.outputs(P, w1 / P.ratio_ring, w2 / P.ratio_sun)
    assert pos_rate == pytest.approx(pos_d, abs=1e-9)


def test_pure_torque_command_leaves_pivot_still():
    """A torque change allocates no pivot rate; in closed loop the pivot does not move."""
    act = at(0.045)
    controller = CascadePI()
    phi_1, phi_2 = exact_measurements(act)
    controller.update(k(0.045), 5.0, phi_1, phi_2, 0.0, 0.0)
    pos_rate_d, _, w1, w2 = controller.rate_references
    pos_rate, pivot_rate = dtm.outputs(P, w1 / P.ratio_ring, w2 / P.ratio_sun)
    assert abs(pivot_rate) < 1e-9 and pos_rate == pytest.approx(pos_rate_d)
    trace = run(at(0.045), CascadePI(), lambda t: (k(0.045), 7.0 if t > 0.1 else 0.0, 0.0), 1.0)
    # only the DTM's inertial coupling and the encoders disturb it (0.05 mm)
    assert np.abs(trace.pivot - 0.045).max() < 5e-5


def test_torque_sign_convention():
    """A positive torque command pushes the link positive: theta_pos leads the output."""
    trace = run(at(0.045, IDEAL), CascadePI(P, IDEAL), lambda t: (k(0.045), 5.0, 0.0), 1.0)
    assert trace.torque[-1] == pytest.approx(5.0, rel=0.01)
    assert trace.deflection[-1] < 0.0  # theta_tau = q_out - theta_pos < 0


@pytest.mark.parametrize("pivot", [0.030, 0.045])
def test_torque_step_settles(pivot):
    """A 7 N·m step settles to its set point (within 1 %) in 1 s at 30 and 45 mm."""
    trace = run(at(pivot), CascadePI(), lambda t: (k(pivot), 7.0, 0.0), 1.0)
    assert np.abs(trace.torque[-100:] - 7.0).max() < 0.07
    assert not trace.contact[-100:].any()


def test_stiffness_step_settles():
    """A 30 -> 45 mm stiffness step settles, the pivot within 0.05 mm, with no torque."""
    trace = run(at(0.030), CascadePI(), lambda t: (k(0.045), 0.0, 0.0), 1.0)
    assert np.abs(trace.pivot[-100:] - 0.045).max() < 5e-5
    assert np.abs(trace.torque).max() < 0.1


def test_load_share_is_two_to_one_plus_the_pivot_hold():
    """Holding 7 N·m at constant stiffness the drive torques satisfy the carrier and pivot
    statics: ring + sun = link torque, (r/R) ring - sun = -back-drive; without the back-drive
    that is the 2:1 share, with it the ring carries the pivot's holding torque too."""
    act = at(0.045, IDEAL)
    trace = run(act, CascadePI(P, IDEAL), lambda t: (k(0.045), 7.0, 0.0), 1.0)
    ring, sun = np.mean(trace.ring_torque[-200:]), np.mean(trace.sun_torque[-200:])
    link = np.mean(trace.torque[-200:])
    s = act.state
    back_drive = kernels.spring(act.constants, s[0], s[1], s[2], 0.0, 0.0)[1]
    rho = P.sun_radius / P.ring_radius
    assert back_drive < -0.1  # toward soft, and not negligible
    assert ring + sun == pytest.approx(link, rel=0.02)
    assert rho * ring - sun == pytest.approx(-back_drive, rel=0.05)


def test_rigid_mode_by_infinite_stiffness():
    """stiffness = inf drives the pivot to l_t and position-controls theta_pos."""
    trace = run(
        at(0.0, IDEAL), CascadePI(P, IDEAL), lambda t: (math.inf, 0.0, 2e-4), 1.5, impedance=True
    )
    assert trace.pivot[-1] == pytest.approx(P.stroke, abs=1e-6)
    # output held at 0, theta_pos at q_eq = 0.2 mrad through k_struct: 20 N·m on the link
    assert np.mean(trace.torque[-200:]) == pytest.approx(D.structural_stiffness * 2e-4, rel=0.05)
    controller = CascadePI()
    _, _, status = controller.update(math.inf, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert status.rigid and not status.deflection_active and not status.envelope_cut
    # a finite stiffness beyond the structure's is brought to the rigid end and reported
    _, _, status = controller.update(2.0 * D.structural_stiffness, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert status.envelope_cut and controller.rate_references[1] > 0.0


def test_impedance_renders_spring_about_equilibrium():
    """update_impedance: torque = tau_ff - k (q - q_eq) with the output held away from q_eq."""
    q_out = 0.05
    trace = run(
        at(0.045),
        CascadePI(),
        lambda t: (k(0.045), 2.0, 0.0),
        1.0,
        output=lambda t: (q_out, 0.0),
        impedance=True,
    )
    assert np.mean(trace.torque[-100:]) == pytest.approx(2.0 - k(0.045) * q_out, rel=0.02)


def test_envelope_cut_is_reported():
    """20 N·m at 30 mm exceeds the 7.35 N·m envelope: it is cut and flagged."""
    trace = run(at(0.030), CascadePI(), lambda t: (k(0.030), 20.0, 0.0), 0.5)
    assert trace.envelope_cut.all()
    assert trace.torque.max() <= 7.35 and not trace.contact.any()


def test_bad_commands_raise_at_the_boundary():
    """NaN or negative stiffness, non-finite torque or equilibrium raise CommandError."""
    for stiffness, torque, eq in [
        (math.nan, 0.0, 0.0),
        (-1.0, 0.0, 0.0),
        (10.0, math.inf, 0.0),
        (10.0, math.nan, 0.0),
        (10.0, 0.0, math.nan),
    ]:
        with pytest.raises(CommandError):
            CascadePI.check_command(stiffness, torque, eq)
    CascadePI.check_command(math.inf, 1.0, 0.0)  # rigid mode is valid


def test_bad_command_in_the_loop_holds_the_last_valid_one():
    """Inside the loop a bad command is rejected, flagged, and the last valid one is held."""
    act = at(0.045)
    phi_1, phi_2 = exact_measurements(act)
    held, twin = CascadePI(), CascadePI()
    held.update(k(0.045), 3.0, phi_1, phi_2, 0.0, 0.0)
    twin.update(k(0.045), 3.0, phi_1, phi_2, 0.0, 0.0)
    i1, i2, status = held.update(math.nan, math.inf, phi_1, phi_2, 0.0, 0.0)
    j1, j2, twin_status = twin.update(k(0.045), 3.0, phi_1, phi_2, 0.0, 0.0)
    assert status.rejected and not twin_status.rejected
    assert (i1, i2) == (j1, j2)
    trace = run(
        at(0.045),
        CascadePI(),
        lambda t: (k(0.045), 7.0 if t < 0.5 else -math.inf, 0.0),
        1.0,
    )
    assert trace.rejected[600:].all() and not trace.rejected[:400].any()
    assert trace.torque[-1] == pytest.approx(7.0, rel=0.02)


def test_current_and_speed_limits_are_respected_and_flagged():
    """Commanded currents never exceed the continuous currents; saturation is flagged."""
    trace = run(at(0.0), CascadePI(), lambda t: (math.inf, 0.0, 0.0), 1.0)
    assert np.abs(trace.currents[:, 0]).max() <= D.motor_1.continuous_current
    assert np.abs(trace.currents[:, 1]).max() <= D.motor_2.continuous_current
    controller = CascadePI()
    _, _, status = controller.update_impedance(k(0.03), 100.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert status.speed_saturated
    _, _, _, w1, w2 = (None, *controller.rate_references)
    assert abs(w1) <= D.motor_1.max_speed * (1 + 1e-12)
    assert abs(w2) <= D.motor_2.max_speed * (1 + 1e-12)


def test_bad_gains_raise():
    """Gains are validated at construction."""
    with pytest.raises(ParameterError, match="rate"):
        CascadeGains(rate=0.0)
    with pytest.raises(ParameterError, match="envelope_margin"):
        CascadeGains(envelope_margin=1.5)


def test_impedance_deflection_kept_inside_the_spring_travel():
    """An equilibrium far from the output is brought inside the deflection envelope, flagged."""
    trace = run(
        at(0.045),
        CascadePI(),
        lambda t: (k(0.045), 0.0, 0.5),
        1.0,
        impedance=True,
    )
    assert trace.envelope_cut[-1] and not trace.contact.any()
    assert np.abs(trace.deflection).max() <= float(vsm.max_deflection(P, 0.045))


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, 1e308])
@pytest.mark.parametrize("which", range(4))
def test_bad_measurements_are_flagged_and_change_nothing(bad, which):
    """A NaN, infinite or absurd measurement gives zero currents, sets sensor_fault, and leaves
    the controller's state as it was (the next valid reading resumes control)."""
    ctrl = CascadePI()
    good = [12.0, -3.0, 0.01, 0.0]  # phi_1, phi_2 [rad], q_out [rad], v_out [rad/s]
    ctrl.update(150.0, 2.0, *good)
    before = ctrl.state.copy()
    reading = list(good)
    reading[which] = bad
    current_1, current_2, status = ctrl.update(150.0, 2.0, *reading)
    assert (current_1, current_2) == (0.0, 0.0) and status.sensor_fault
    for name in before.dtype.names:
        if name != "status_flags":
            assert ctrl.state[name] == before[name] or (
                math.isnan(ctrl.state[name]) and math.isnan(before[name])
            ), name
    current_1, current_2, status = ctrl.update(150.0, 2.0, *good)
    assert not status.sensor_fault and math.isfinite(current_1) and math.isfinite(current_2)


def test_stiffness_holds_at_the_envelope():
    """At 45 mm and 90 % of the envelope torque the load back-drives the pivot (> 5 N·m
    toward soft); the loops hold it: pivot within 0.01 mm of its set point after settling,
    the torque delivered within the backlash's share."""
    pivot = 0.045
    torque = 0.9 * float(vsm.max_torque(P, pivot))
    act = at(pivot)
    trace = run(act, CascadePI(), lambda t: (k(pivot), torque if t > 0.1 else 0.0, 0.0), 1.5)
    s = act.state
    back_drive = kernels.spring(act.constants, s[0], s[1], s[2], 0.0, 0.0)[1]
    assert back_drive < -5.0
    assert np.abs(trace.pivot[-300:] - pivot).max() < 1e-5
    assert np.mean(trace.torque[-300:]) == pytest.approx(torque, rel=0.01)


@pytest.mark.parametrize("pivot", [0.030, 0.045])
def test_backlash_compensation_delivers_the_torque(pivot):
    """With the backlash inverse the held torque is the command within 1 %; without it the
    torque falls short, by up to k b/2 (the dead zone's share, the paper's clearance error;
    measured: 75-80 % of it at 30 and 45 mm)."""
    from dataclasses import replace

    results = []
    for weight in (1.0, 0.0):
        gains = replace(CascadeGains(), backlash_compensation=weight)
        trace = run(at(pivot), CascadePI(P, D, gains), lambda t: (k(pivot), 5.0, 0.0), 1.0)
        results.append(np.mean(trace.torque[-200:]))
    compensated, uncompensated = results
    assert compensated == pytest.approx(5.0, rel=0.01)
    shortfall = k(pivot) * 0.5 * D.backlash
    assert 0.5 * shortfall < 5.0 - uncompensated < 1.05 * shortfall
