"""Tests of the overlay geometry: stiffness ellipsoid, colour map, torque bars, hand path."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exo_vsa.exceptions import ParameterError
from exo_vsa.viz import overlays as ov

_floats = st.floats(-1.0, 1.0)


def _spd(seed_values, scale):
    a = np.array(seed_values).reshape(3, 3)
    return scale * (a @ a.T + 0.05 * np.eye(3))


@settings(max_examples=60, deadline=None)
@given(st.lists(_floats, min_size=9, max_size=9), st.floats(10.0, 5000.0))
def test_ellipsoid_axes_are_the_eigendecomposition(values, scale):
    """K a_i = lambda_i a_i for every axis, axes orthonormal and right-handed, radii = s lambda."""
    stiffness = _spd(values, scale)
    e = ov.stiffness_ellipsoid(stiffness, metres_per_stiffness=1e-4, max_radius=1e9, scale="linear")
    assert e.valid and not e.clipped
    np.testing.assert_allclose(e.axes.T @ e.axes, np.eye(3), atol=1e-9)
    assert np.linalg.det(e.axes) == pytest.approx(1.0)
    for i in range(3):
        np.testing.assert_allclose(
            stiffness @ e.axes[:, i], e.eigenvalues[i] * e.axes[:, i], atol=1e-8 * scale
        )
    np.testing.assert_allclose(np.sort(np.linalg.eigvalsh(stiffness)), e.eigenvalues, rtol=1e-9)
    np.testing.assert_allclose(e.radii, 1e-4 * e.eigenvalues)
    # The ellipsoid rebuilt from its axes and eigenvalues is the matrix itself.
    np.testing.assert_allclose(
        e.axes @ np.diag(e.eigenvalues) @ e.axes.T, stiffness, atol=1e-8 * scale
    )


def test_ellipsoid_of_a_diagonal_stiffness_lies_along_the_world_axes():
    """diag(100, 400, 900) N/m, linear scale: axes are +-x, y, z and radii 0.01, 0.04, 0.09 m."""
    e = ov.stiffness_ellipsoid(np.diag([100.0, 400.0, 900.0]), scale="linear")
    np.testing.assert_allclose(np.abs(e.axes), np.eye(3), atol=1e-12)
    np.testing.assert_allclose(e.radii, [0.01, 0.04, 0.09])


def test_log_radius_adds_one_step_per_decade():
    """Default (log) radii: 0 at 0, monotonic, + METRES_PER_DECADE per tenfold stiffness."""
    e = ov.stiffness_ellipsoid(np.diag([0.0, 1e3, 1e4]))
    assert e.radii[0] == 0.0
    assert e.radii[2] - e.radii[1] == pytest.approx(ov.METRES_PER_DECADE, rel=0.01)
    np.testing.assert_allclose(e.radii, ov.log_radius(e.eigenvalues))
    k = np.geomspace(1.0, 1e6, 50)
    assert np.all(np.diff(ov.log_radius(k)) > 0)


def test_allocator_scale_stiffness_is_not_capped_on_the_log_scale():
    """10^5 N/m (an allocator's radial stiffness) draws 0.2 m, inside the 0.3 m cap."""
    e = ov.stiffness_ellipsoid(np.diag([200.0, 500.0, 1e5]))
    assert e.valid and not e.clipped
    assert e.radii.max() == pytest.approx(0.2, abs=0.001)


def test_ellipsoid_uses_the_symmetric_part():
    """An antisymmetric addition (no stored energy) does not change the ellipsoid."""
    k = np.diag([200.0, 300.0, 500.0])
    skew = np.array([[0, 50.0, 0], [-50.0, 0, 0], [0, 0, 0]])
    np.testing.assert_allclose(
        ov.stiffness_ellipsoid(k + skew).radii, ov.stiffness_ellipsoid(k).radii
    )


@pytest.mark.parametrize("bad", [math.inf, math.nan, -math.inf])
def test_non_finite_stiffness_gives_an_invalid_record(bad):
    """inf/NaN entries give valid=False and zero radii, never an exception."""
    k = np.eye(3) * 100.0
    k[1, 1] = bad
    e = ov.stiffness_ellipsoid(k)
    assert not e.valid and "non-finite" in e.reason
    assert np.all(e.radii == 0)


def test_indefinite_stiffness_is_flagged():
    """A negative eigenvalue gives valid=False naming it."""
    e = ov.stiffness_ellipsoid(np.diag([100.0, -5.0, 50.0]))
    assert not e.valid and "negative eigenvalue" in e.reason


def test_large_radii_are_clipped_and_flagged():
    """A radius above max_radius is capped at it and clipped=True."""
    e = ov.stiffness_ellipsoid(np.diag([100.0, 1e5, 200.0]), max_radius=0.3, scale="linear")
    assert e.clipped and e.valid
    assert e.radii.max() == pytest.approx(0.3)
    assert e.radii.min() == pytest.approx(0.01)


def test_ellipsoid_rejects_bad_input():
    """Wrong shape or scale raises ParameterError naming the field."""
    with pytest.raises(ParameterError, match="stiffness"):
        ov.stiffness_ellipsoid(np.eye(2))
    with pytest.raises(ParameterError, match="metres_per_stiffness"):
        ov.stiffness_ellipsoid(np.eye(3), metres_per_stiffness=0.0)
    with pytest.raises(ParameterError, match="scale"):
        ov.stiffness_ellipsoid(np.eye(3), scale="cubic")


def test_colour_map_is_log_scaled_between_its_ends():
    """k_min is pale yellow, k_max dark red, the geometric mean orange; darker when stiffer;
    saturates outside."""
    assert ov.stiffness_fraction(1.0, 1.0, 100.0) == 0.0
    assert ov.stiffness_fraction(10.0, 1.0, 100.0) == pytest.approx(0.5)
    assert ov.stiffness_fraction(100.0, 1.0, 100.0) == 1.0
    assert ov.stiffness_fraction(0.0, 1.0, 100.0) == 0.0
    assert ov.stiffness_fraction(math.inf, 1.0, 100.0) == 1.0
    assert ov.stiffness_colour(10.0, 1.0, 100.0) == pytest.approx((0.96, 0.52, 0.10))
    pale, dark = ov.stiffness_colour(1.0, 1.0, 100.0), ov.stiffness_colour(100.0, 1.0, 100.0)
    assert min(pale) > 0.5 and max(dark) < 0.6
    for colour in (pale, dark):  # never blue: the actuator cylinders and the sky are
        assert colour[0] > colour[2]
    brightness = [sum(ov.stiffness_colour(k, 1.0, 100.0)) for k in np.geomspace(1, 100, 20)]
    assert np.all(np.diff(brightness) < 0)  # darker when stiffer
    with pytest.raises(ParameterError):
        ov.stiffness_fraction(5.0, 10.0, 1.0)


def test_torque_bar_is_signed_and_capped():
    """Length = gain * torque with the torque's sign; beyond the cap it is capped and flagged."""
    assert ov.torque_bar_length(5.0) == (pytest.approx(0.05), False)
    assert ov.torque_bar_length(-5.0) == (pytest.approx(-0.05), False)
    assert ov.torque_bar_length(-100.0) == (pytest.approx(-ov.MAX_BAR_LENGTH), True)
    assert ov.torque_bar_length(math.nan) == (0.0, True)


def test_hand_path_drops_nan_rows_and_decimates_in_order():
    """NaN rows are dropped, at most max_points remain, the first and last are kept."""
    points = np.column_stack([np.arange(5000.0), np.zeros(5000), np.zeros(5000)])
    points[10] = np.nan
    path = ov.hand_path(points, max_points=100)
    assert len(path) <= 100 and np.all(np.isfinite(path))
    assert path[0, 0] == 0.0 and path[-1, 0] == 4999.0
    assert np.all(np.diff(path[:, 0]) > 0)
