"""Tests of exo_vsa.actuator.motor: catalogue-class defaults give Table I's ratings."""

import math

import pytest

from exo_vsa.actuator.motor import (
    MotorParams,
    friction_torque,
    m1_dt50,
    m2_ec60,
    saturate_current,
    shaft_torque,
)
from exo_vsa.actuator.params import DSOVSAParams
from exo_vsa.exceptions import ParameterError


def test_nominal_torque_from_motor_figures():
    """Continuous motor torques through the gears and the 2:1 share give 55.7 N·m."""
    p = DSOVSAParams()
    m1, m2 = m1_dt50(), m2_ec60()
    through_ring = abs(p.ratio_ring) * m1.continuous_torque / p.alpha
    through_sun = p.ratio_sun * m2.continuous_torque / (1.0 - p.alpha)
    assert min(through_ring, through_sun) == pytest.approx(55.7, rel=1e-9)
    assert m1.continuous_torque == pytest.approx(m2.continuous_torque)  # equal motor torques


def test_nominal_speed_from_motor_limits():
    """The motors' speed limits at constant stiffness give 43 rpm at the output."""
    p = DSOVSAParams()
    m1, m2 = m1_dt50(), m2_ec60()
    speed = min(m1.max_speed / abs(p.ratio_ring), m2.max_speed / p.ratio_sun)
    assert speed * 60.0 / (2.0 * math.pi) == pytest.approx(43.0, rel=1e-9)


def test_driver_saturates_and_friction_opposes_motion():
    """The driver clips at the continuous current; friction is odd and opposes the rate."""
    m = m1_dt50()
    assert saturate_current(m, 100.0) == m.continuous_current
    assert saturate_current(m, -100.0) == -m.continuous_current
    assert saturate_current(m, 0.5) == 0.5
    for rate in (0.1, 5.0, 400.0):
        assert friction_torque(m, rate) > 0.0
        assert friction_torque(m, -rate) == pytest.approx(-friction_torque(m, rate))
    assert shaft_torque(m, 0.0, 0.0) == 0.0
    assert shaft_torque(m, 1e3, 0.0) == pytest.approx(m.continuous_torque)


def test_bad_motor_parameter_raises():
    """A non-positive inertia or a NaN is refused with the field named."""
    with pytest.raises(ParameterError, match="rotor_inertia"):
        MotorParams("x", 0.0, 0.1, 1.0, 100.0, 0.0, 0.0)
    with pytest.raises(ParameterError, match="coulomb_friction"):
        MotorParams("x", 1e-5, 0.1, 1.0, 100.0, 0.0, math.nan)


def _ideal(motor):
    """The motor without friction (the envelope is the driver's)."""
    from dataclasses import replace

    return replace(motor, viscous_friction=0.0, coulomb_friction=0.0)


@pytest.mark.parametrize("factory", [m1_dt50, m2_ec60])
def test_torque_speed_envelope_falls_linearly_to_no_load(factory):
    """Max shaft torque: the continuous torque up to the corner speed, then a straight line
    to zero at the no-load speed V / k_e, above the rated speed."""
    m = _ideal(factory())
    corner, no_load = m.corner_speed, m.no_load_speed
    assert m.max_speed < no_load
    assert shaft_torque(m, 1e3, 0.5 * corner) == pytest.approx(m.continuous_torque)
    for fraction in (0.0, 0.25, 0.5, 0.75, 1.0):
        speed = corner + fraction * (no_load - corner)
        expected = m.continuous_torque * (1.0 - fraction)
        assert shaft_torque(m, 1e3, speed) == pytest.approx(expected, abs=1e-9)
    assert shaft_torque(m, 1e3, 1.2 * no_load) <= 0.0  # beyond: the driver only brakes
    # braking: the window is symmetric about the back-EMF current
    assert shaft_torque(m, -1e3, 0.5 * corner) == pytest.approx(-m.continuous_torque)


@pytest.mark.parametrize(("factory", "rated"), [(m1_dt50, 150.0), (m2_ec60, 80.0)])
def test_power_bound_is_the_rated_power(factory, rated):
    """The envelope's largest shaft power is the motor's rated power (150 W, 80 W)."""
    m = _ideal(factory())
    speeds = [m.no_load_speed * k / 2000.0 for k in range(2001)]
    powers = [speed * shaft_torque(m, 1e3, speed) for speed in speeds]
    assert max(powers) == pytest.approx(rated, rel=1e-3)
    assert m.peak_power == pytest.approx(rated)


def test_voltage_off_switch():
    """supply_voltage = inf: the current limit only (the ideal driver)."""
    from dataclasses import replace

    m = replace(_ideal(m1_dt50()), supply_voltage=math.inf)
    assert shaft_torque(m, 1e3, 10.0 * m.max_speed) == pytest.approx(m.continuous_torque)
    with pytest.raises(ParameterError, match="resistance"):
        replace(m, resistance=0.0)
