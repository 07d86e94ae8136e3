"""Tests of exo_vsa.actuator.sensors: encoder quantisation."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from exo_vsa.actuator.params import DSOVSAParams
from exo_vsa.actuator.sensors import quantise
from exo_vsa.exceptions import ParameterError

RES = DSOVSAParams().encoder_resolution


@given(st.floats(-100.0, 100.0))
def test_quantised_angle_is_a_count_below_the_truth(angle):
    """The reading is an integer number of pulses, within one pulse below the angle."""
    reading = quantise(angle, RES)
    assert -RES * (1 + 1e-9) <= reading - angle <= 1e-12
    assert abs(reading / RES - round(reading / RES)) < 1e-6


def test_default_resolution_is_the_papers():
    """0.088 deg/pulse; zero resolution is an ideal sensor; a negative one is refused."""
    assert math.degrees(RES) == pytest.approx(0.088)
    assert quantise(0.1234, 0.0) == 0.1234
    assert quantise(math.radians(0.1), RES) == pytest.approx(RES)
    with pytest.raises(ParameterError, match="resolution"):
        quantise(0.0, -1.0)
