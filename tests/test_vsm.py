"""Tests of the variable stiffness mechanism against the paper's published values."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exo_vsa.actuator import DSOVSAParams, vsm
from exo_vsa.exceptions import ExoVsaError, ParameterError
from exo_vsa.units import to_nm_per_deg

P = DSOVSAParams()


def test_stiffness_matches_paper_values():
    """0.321 N·m/deg at 30 mm and 2.888 at 45 mm (paper, to 0.5 %), 0 at 0."""
    assert to_nm_per_deg(vsm.stiffness(P, 0.030)) == pytest.approx(0.321, rel=5e-3)
    assert to_nm_per_deg(vsm.stiffness(P, 0.045)) == pytest.approx(2.888, rel=5e-3)
    assert vsm.stiffness(P, 0.0) == 0.0


def test_stiffness_rigid_end_is_infinite():
    """The rigid end (pivot = l_t) returns inf, documented."""
    assert vsm.stiffness(P, P.stroke) == math.inf
    assert vsm.pivot_for_stiffness(P, math.inf) == P.stroke


def test_stiffness_is_monotone():
    """Stiffness strictly increases along the stroke."""
    pivot = np.linspace(0.0, P.stroke * 0.999, 2000)
    assert np.all(np.diff(vsm.stiffness(P, pivot)) > 0.0)


@given(st.floats(min_value=1e-6, max_value=0.0599))
def test_stiffness_inverse_round_trip(pivot):
    """pivot_for_stiffness inverts stiffness to 1e-9 relative over the open stroke."""
    assert vsm.pivot_for_stiffness(P, vsm.stiffness(P, pivot)) == pytest.approx(pivot, rel=1e-9)


@given(st.floats(min_value=0.0, max_value=math.pi))
def test_hypocycloid_round_trip(theta):
    """angle_from_pivot inverts pivot_from_angle; the stroke is 2 R0."""
    pivot = vsm.pivot_from_angle(P, theta)
    assert 0.0 <= pivot <= P.stroke
    assert vsm.angle_from_pivot(P, pivot) == pytest.approx(theta, abs=1e-6)
    assert vsm.pivot_from_angle(P, math.pi) == pytest.approx(P.stroke, rel=1e-12)


def test_array_inputs_keep_shape():
    """Functions take arrays and return arrays of the same shape."""
    pivot = np.array([[0.0, 0.01], [0.03, 0.06]])
    for function in (vsm.stiffness, vsm.max_deflection, vsm.max_torque, vsm.angle_from_pivot):
        assert np.shape(function(P, pivot)) == (2, 2)


def test_max_deflection_crossover():
    """30 deg below the ~26 mm crossover, spring-bound (decreasing) above it."""
    crossover = vsm.crossover_pivot(P)
    assert crossover == pytest.approx(0.026, abs=0.5e-3)
    below = np.linspace(0.0, crossover * 0.999, 50)
    assert np.allclose(vsm.max_deflection(P, below), math.radians(30.0))
    above = np.linspace(crossover * 1.001, P.stroke * 0.999, 50)
    bound = vsm.max_deflection(P, above)
    assert np.all(bound < math.radians(30.0))
    assert np.all(np.diff(bound) < 0.0)
    expected = P.spring_max_compression * (P.stroke - above) / (P.output_radius * above)
    assert np.allclose(bound, expected)
    assert vsm.max_deflection(P, P.stroke) == 0.0


def test_max_torque_envelope():
    """7.35 N·m at 30 mm, 22.1 N·m at 45 mm (reference), capped by the nominal torque."""
    assert vsm.max_torque(P, 0.030) == pytest.approx(7.35, abs=0.01)
    assert vsm.max_torque(P, 0.045) == pytest.approx(22.1, abs=0.1)
    assert vsm.max_torque(P, 0.059) == P.nominal_torque
    assert vsm.max_torque(P, P.stroke) == P.nominal_torque
    assert vsm.max_torque(P, 0.0) == 0.0


def test_elastic_energy_at_full_spring_travel():
    """Energy at the spring's full travel is 1/2 k_s h^2 = 1.47 J at any pivot above crossover."""
    for pivot in (0.030, 0.045, 0.055):
        deflection = vsm.max_deflection(P, pivot)
        assert vsm.elastic_energy(P, pivot, deflection) == pytest.approx(1.47, abs=0.005)
    assert vsm.elastic_energy(P, P.stroke, 0.0) == 0.0


def test_elastic_energy_is_work_of_spring_torque():
    """Energy equals the integral of the spring torque over the deflection (trapezoid)."""
    angle = np.linspace(0.0, 0.2, 2001)
    torque = vsm.stiffness(P, 0.040) * angle
    work = float(np.sum(0.5 * (torque[1:] + torque[:-1]) * np.diff(angle)))
    assert vsm.elastic_energy(P, 0.040, 0.2) == pytest.approx(work, rel=1e-6)


@pytest.mark.parametrize("pivot", [-1e-6, 0.0601, math.nan])
def test_bad_pivot_raises(pivot):
    """Pivot outside [0, l_t] or NaN raises ParameterError naming 'pivot'."""
    for function in (vsm.stiffness, vsm.max_deflection, vsm.max_torque, vsm.angle_from_pivot):
        with pytest.raises(ParameterError, match="pivot"):
            function(P, pivot)


@pytest.mark.parametrize("value", [-1.0, math.nan])
def test_bad_stiffness_raises(value):
    """Negative or NaN stiffness raises ParameterError naming 'stiffness'."""
    with pytest.raises(ParameterError, match="stiffness"):
        vsm.pivot_for_stiffness(P, value)


def test_bad_angle_and_deflection_raise():
    """Pivot angle outside [0, pi] and deflection beyond the envelope raise."""
    with pytest.raises(ParameterError, match="theta_pivot"):
        vsm.pivot_from_angle(P, 3.2)
    with pytest.raises(ParameterError, match="deflection"):
        vsm.elastic_energy(P, 0.045, 0.5)
    with pytest.raises(ExoVsaError):
        vsm.elastic_energy(P, 0.045, math.nan)


@settings(deadline=None)  # the first example compiles the laws (numba), not a timing property
@given(st.floats(min_value=1e-3, max_value=55.0))
def test_stiffness_for_torque_inverts_the_envelope(torque):
    """max_torque at the pivot of stiffness_for_torque(tau) is tau (the envelope's inverse)."""
    stiffness = vsm.stiffness_for_torque(P, torque)
    pivot = vsm.pivot_for_stiffness(P, stiffness)
    assert vsm.max_torque(P, pivot) == pytest.approx(torque, rel=1e-9)
    softer = vsm.pivot_for_stiffness(P, 0.99 * stiffness)
    assert vsm.max_torque(P, softer) < torque


def test_stiffness_for_torque_refuses_beyond_nominal():
    """A torque above the nominal torque raises, naming 'torque'."""
    with pytest.raises(ParameterError, match="torque"):
        vsm.stiffness_for_torque(P, 60.0)
