"""Minimum-jerk profiles and sampled waypoint references."""

import numpy as np
import pytest

from exo_vsa.exceptions import ParameterError
from exo_vsa.tasks.trajectory import minimum_jerk, waypoint_reference


def test_minimum_jerk_boundary_conditions():
    """Position hits start and end; velocity and acceleration vanish at both ends."""
    start, end = np.array([0.2, -1.0]), np.array([1.5, 0.5])
    x, xd, xdd = minimum_jerk(start, end, 2.0, np.array([0.0, 2.0]))
    np.testing.assert_allclose(x[0], start, atol=1e-15)
    np.testing.assert_allclose(x[1], end, atol=1e-15)
    np.testing.assert_allclose(xd, 0.0, atol=1e-15)
    np.testing.assert_allclose(xdd, 0.0, atol=1e-15)


def test_minimum_jerk_derivatives_match_finite_differences():
    """Velocity and acceleration are the time derivatives of position (central differences)."""
    t = np.linspace(0.01, 0.99, 50)
    h = 1e-6
    x, xd, xdd = minimum_jerk(np.zeros(1), np.ones(1), 1.0, t)
    xp, xdp, _ = minimum_jerk(np.zeros(1), np.ones(1), 1.0, t + h)
    xm, xdm, _ = minimum_jerk(np.zeros(1), np.ones(1), 1.0, t - h)
    np.testing.assert_allclose(xd, (xp - xm) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(xdd, (xdp - xdm) / (2 * h), atol=1e-5)


def test_minimum_jerk_peak_velocity_is_15_8_of_mean():
    """Peak speed at mid-move is 1.875 times the mean speed (Flash & Hogan 1985)."""
    _, xd, _ = minimum_jerk(np.zeros(1), np.ones(1), 1.0, np.array([0.5]))
    assert xd[0, 0] == pytest.approx(1.875)


def test_waypoint_reference_visits_waypoints_and_is_continuous():
    """The sampled reference reaches every waypoint, holds there, and never jumps."""
    points = np.array([[0.0, 0.0], [1.0, 2.0], [0.0, 0.0]])
    ref = waypoint_reference(points, 1.0, 0.5, 6.0, 1e-3)
    assert len(ref) == 6001
    np.testing.assert_allclose(ref.position[0], points[0])
    np.testing.assert_allclose(ref.position[ref.index(1.5)], points[1], atol=1e-12)
    np.testing.assert_allclose(ref.position[ref.index(3.0)], points[2], atol=1e-12)
    step = np.abs(np.diff(ref.position, axis=0)).max()
    assert step < 2.0 * 1.875 * 1e-3 * 1.01
    np.testing.assert_allclose(ref.velocity[ref.index(1.75)], 0.0, atol=1e-12)


def test_waypoint_reference_rejects_bad_input():
    """Bad waypoints, move time or dt raise ParameterError naming the field."""
    with pytest.raises(ParameterError, match="waypoints"):
        waypoint_reference([[0.0]], 1.0, 0.0, 1.0, 1e-3)
    with pytest.raises(ParameterError, match="move_time"):
        waypoint_reference([[0.0], [1.0]], -1.0, 0.0, 1.0, 1e-3)
    with pytest.raises(ParameterError, match="dt"):
        waypoint_reference([[0.0], [1.0]], 1.0, 0.0, 1.0, 0.0)
