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
