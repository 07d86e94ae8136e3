"""Tests of DSOVSAParams validation."""

import dataclasses
import math

import pytest

from exo_vsa.actuator import DSOVSAParams
from exo_vsa.exceptions import ExoVsaError, ParameterError


def test_defaults_are_the_prototype():
    """Defaults are the paper's prototype in SI units."""
    p = DSOVSAParams()
    assert p.stroke == 0.060 and p.ring_radius == 0.036 and p.sun_radius == 0.018
    assert p.alpha == pytest.approx(2.0 / 3.0)
    assert p.max_deflection_mech == pytest.approx(math.pi / 6)


def test_frozen():
    """Parameters are immutable."""
    with pytest.raises(dataclasses.FrozenInstanceError):
        DSOVSAParams().stroke = 1.0  # type: ignore[misc]


@pytest.mark.parametrize(
    "field",
    [
        "ring_radius",
        "sun_radius",
        "internal_gear_radius",
        "output_radius",
        "spring_constant",
        "spring_max_compression",
        "nominal_torque",
    ],
)
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf])
def test_non_positive_or_non_finite_refused(field, value):
    """Non-finite or non-positive lengths, radii and spring constants raise, naming the field."""
    kwargs = {field: value}
    if field == "internal_gear_radius" and math.isfinite(value) and value > 0:
        kwargs["stroke"] = 2 * value
    with pytest.raises(ParameterError, match=field) as info:
        DSOVSAParams(**kwargs)
    assert info.value.field == field
    assert isinstance(info.value, ExoVsaError)


def test_stroke_must_match_internal_gear():
    """A stroke that is not 2*R0 raises, naming 'stroke' and the valid value."""
    with pytest.raises(ParameterError, match=r"stroke = 0\.05 .*0\.06"):
        DSOVSAParams(stroke=0.05)
    assert DSOVSAParams(internal_gear_radius=0.02, stroke=0.04).stroke == 0.04


@pytest.mark.parametrize("value", [0.0, -0.1, math.pi / 2, 2.0])
def test_deflection_limit_range(value):
    """A mechanical deflection limit outside (0, pi/2) raises."""
    with pytest.raises(ParameterError, match=r"max_deflection_mech.*\(0, pi/2\)"):
        DSOVSAParams(max_deflection_mech=value)


def test_zero_gear_ratio_refused():
    """A zero gear ratio raises."""
    with pytest.raises(ParameterError, match="ratio_sun"):
        DSOVSAParams(ratio_sun=0.0)
