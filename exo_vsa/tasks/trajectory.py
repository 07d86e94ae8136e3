"""Minimum-jerk profiles and sampled references (precomputed at setup, indexed per tick).

Minimum-jerk point-to-point motion (Flash & Hogan, J. Neurosci. 5, 1985): with
``s = t / T`` in [0, 1],

.. math::
    x(t) = x_0 + (x_1 - x_0)(10 s^3 - 15 s^4 + 6 s^5),

zero velocity and acceleration at both ends.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from exo_vsa.exceptions import ParameterError


def minimum_jerk(
    start: np.ndarray, end: np.ndarray, duration: float, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity and acceleration of a minimum-jerk move at times ``t``.

    Args:
        start: Start point (d,) [any unit u].
        end: End point (d,) [u].
        duration: Move time T [s], > 0.
        t: Times (N,) [s]; clamped to [0, T] (before: at rest at start, after: at rest at end).

    Returns:
        ``(x (N, d) [u], xd (N, d) [u/s], xdd (N, d) [u/s^2])``.

    Raises:
        ParameterError: ``duration`` not > 0.
    """
    if not (np.isfinite(duration) and duration > 0.0):
        raise ParameterError("duration", duration, "a finite value > 0 [s]")
    start = np.atleast_1d(np.asarray(start, dtype=float))
    delta = np.atleast_1d(np.asarray(end, dtype=float)) - start
    s = np.clip(np.asarray(t, dtype=float) / duration, 0.0, 1.0)[:, None]
    shape = s**3 * (10.0 - 15.0 * s + 6.0 * s**2)
    rate = 30.0 * s**2 * (1.0 - s) ** 2 / duration
    curvature = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / duration**2
    return start + delta * shape, delta * rate, delta * curvature


@dataclass(frozen=True)
class SampledReference:
    """A reference sampled at the control period: row ``i`` is time ``i * dt``.

    Attributes:
        dt: Sample period [s].
        position: (N, d) [u].
        velocity: (N, d) [u/s].
        acceleration: (N, d) [u/s^2].
    """

    dt: float
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    def index(self, t: float) -> int:
        """Row nearest to time ``t`` [s], held at the last row after the end."""
        i = int(t / self.dt + 0.5)
        last = self.position.shape[0] - 1
        return i if 0 <= i < last else (0 if i < 0 else last)

    def __len__(self) -> int:
        return int(self.position.shape[0])


def waypoint_reference(
    waypoints: Sequence[Sequence[float]] | Sequence[np.ndarray] | np.ndarray,
    move_time: float | Sequence[float],
    hold_time: float,
    duration: float,
    dt: float,
) -> SampledReference:
    """Minimum-jerk moves through ``waypoints`` with a hold at each, cycled to fill ``duration``.

    The reference starts at rest at ``waypoints[0]``, holds ``hold_time``, moves to the next
    waypoint in ``move_time``, and so on; after the last waypoint it starts again from the
    first (so the waypoint list should end where it started for a smooth cycle). Rows cover
    ``[0, duration]`` at ``dt``.

    Args:
        waypoints: (W, d) points [u], W >= 2.
        move_time: Time of each move [s] (scalar or one per move, W - 1).
        hold_time: Rest at each waypoint before moving on [s], >= 0.
        duration: Total time covered [s], > 0.
        dt: Sample period [s], > 0.

    Raises:
        ParameterError: A bad argument (named).
    """
    points = np.asarray(waypoints, dtype=float)
    if points.ndim != 2 or points.shape[0] < 2 or not np.isfinite(points).all():
        raise ParameterError("waypoints", points.shape, "(W >= 2, d) finite points")
    moves = np.broadcast_to(np.asarray(move_time, dtype=float), (points.shape[0] - 1,))
    if not (np.isfinite(moves).all() and (moves > 0.0).all()):
        raise ParameterError("move_time", move_time, "finite values > 0 [s]")
    for name, value, low in (("hold_time", hold_time, 0.0), ("duration", duration, 1e-12)):
        if not (np.isfinite(value) and value >= low):
            raise ParameterError(name, value, f"a finite value >= {low} [s]")
    if not (np.isfinite(dt) and 0.0 < dt <= duration):
        raise ParameterError("dt", dt, f"a finite value in (0, duration = {duration}] [s]")
    n = int(round(duration / dt)) + 1
    times = np.arange(n) * dt
    position = np.empty((n, points.shape[1]))
    velocity = np.zeros_like(position)
    acceleration = np.zeros_like(position)
    cycle = float(np.sum(moves) + hold_time * (points.shape[0] - 1))
    local = np.mod(times, cycle)
    start_time = 0.0
    position[:] = points[0]
    for k, move in enumerate(moves):
        move_start = start_time + hold_time
        in_segment = (local >= start_time) & (local < move_start + move)
        x, xd, xdd = minimum_jerk(points[k], points[k + 1], float(move), local - move_start)
        position[in_segment] = x[in_segment]
        velocity[in_segment] = xd[in_segment]
        acceleration[in_segment] = xdd[in_segment]
        start_time = move_start + move
    return SampledReference(dt, position, velocity, acceleration)
