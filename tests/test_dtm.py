"""Tests of the differential transmission kinematics and statics."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from exo_vsa.actuator import DSOVSAParams, dtm

P = DSOVSAParams()
angles = st.floats(min_value=-10.0, max_value=10.0)


@given(angles, angles)
def test_forward_inverse_round_trip(theta_ring, theta_sun):
    """inputs(outputs(x)) == x and outputs(inputs(y)) == y."""
    pos, pivot = dtm.outputs(P, theta_ring, theta_sun)
    ring, sun = dtm.inputs(P, pos, pivot)
    assert ring == pytest.approx(theta_ring, abs=1e-12)
    assert sun == pytest.approx(theta_sun, abs=1e-12)
    assert dtm.outputs(P, *dtm.inputs(P, pos, pivot)) == pytest.approx((pos, pivot), abs=1e-12)


@given(angles)
def test_pure_pivot_change_leaves_position(pivot_rate):
    """A pure pivot change through the velocity allocation leaves theta_pos still."""
    w1, w2 = dtm.motor_rates(P, 0.0, pivot_rate)
    pos_rate, pivot_out = dtm.outputs(P, *dtm.gear_angles(P, w1, w2))
    assert abs(pos_rate) < 1e-12
    assert pivot_out == pytest.approx(pivot_rate, abs=1e-12)


@given(angles)
def test_pure_position_change_leaves_pivot(pos_rate):
    """A pure position change leaves theta_pivot still; both motors move."""
    w1, w2 = dtm.motor_rates(P, pos_rate, 0.0)
    pos_out, pivot_rate = dtm.outputs(P, *dtm.gear_angles(P, w1, w2))
    assert abs(pivot_rate) < 1e-12
    assert pos_out == pytest.approx(pos_rate, abs=1e-12)


def test_paper_allocation_erratum_is_not_used():
    """The paper's eqs. 22-23 (pivot terms swapped) would move theta_pos; ours does not."""
    ratio = P.sun_radius / P.ring_radius
    ring_paper, sun_paper = -1.0, ratio * 1.0  # Omega = -pivot_rate, omega = +(r/R) pivot_rate
    pos_paper, _ = dtm.outputs(P, ring_paper, sun_paper)
    assert abs(pos_paper) > 0.1
    pos_ours, _ = dtm.outputs(P, *dtm.inputs(P, 0.0, 1.0))
    assert abs(pos_ours) < 1e-15


def test_torque_split_is_two_to_one():
    """Ring carries 2/3, sun 1/3; motor torques equal in magnitude (~0.37 N·m at 55.7 N·m)."""
    ring, sun = dtm.torque_split(P, P.nominal_torque)
    assert ring / sun == pytest.approx(2.0)
    assert ring + sun == pytest.approx(P.nominal_torque)
    m1, m2 = dtm.motor_torques(P, ring, sun)
    assert abs(m1) == pytest.approx(abs(m2))
    assert abs(m1) == pytest.approx(0.37, abs=0.005)


@given(angles, angles, angles, angles)
def test_power_balance(tau_ring, tau_sun, ring_rate, sun_rate):
    """Power in at ring and sun equals power out at position and pivot (virtual work)."""
    pos_rate, pivot_rate = dtm.outputs(P, ring_rate, sun_rate)
    tau_pos, tau_pivot = dtm.generalized_torques(P, tau_ring, tau_sun)
    power_in = tau_ring * ring_rate + tau_sun * sun_rate
    power_out = tau_pos * pos_rate + tau_pivot * pivot_rate
    assert power_in == pytest.approx(power_out, abs=1e-9)


def test_torque_split_loads_no_pivot():
    """The split torques put no generalised torque on the pivot."""
    ring, sun = dtm.torque_split(P, np.array([1.0, -7.0, 55.7]))
    pos, pivot = dtm.generalized_torques(P, ring, sun)
    assert np.allclose(pivot, 0.0)
    assert np.allclose(pos, [1.0, -7.0, 55.7])


def test_motor_side_round_trip():
    """motor_angles and gear_angles are inverse; n1 flips the sign."""
    phi1, phi2 = dtm.motor_angles(P, 0.1, 0.2)
    assert phi1 == pytest.approx(-10.0) and phi2 == pytest.approx(10.0)
    assert dtm.gear_angles(P, phi1, phi2) == pytest.approx((0.1, 0.2))
