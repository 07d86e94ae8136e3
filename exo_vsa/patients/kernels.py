"""Compiled per-tick torques of the built-in patient models (numba, no fast-math).

The simulator asks the patient for its joint torques every 1 ms tick; on four joints the
interpreter's per-operation cost dominated these few lines (``bench/tick.py``), so the models
call these functions with their parameter rows (SI units, one row per joint).
"""

from __future__ import annotations

import math

from exo_vsa._numba import njit


@njit(cache=True)
def passive_torque(rows, amplitude: float, rate: float, q, v, out) -> None:  # noqa: ANN001
    """Relaxed-arm moment per joint (:mod:`exo_vsa.patients.passive`) into ``out`` [N·m].

    Args:
        rows: (n, 5) per joint: rest [rad], stiffness [N·m/rad], damping [N·m·s/rad],
            lower and upper end of range [rad].
        amplitude: Stop amplitude A [N·m].
        rate: Stop rate B [1/rad].
        q, v: Joint angles [rad] and rates [rad/s] (the first n entries are used).
        out: (n,) written.
    """
    for j in range(rows.shape[0]):
        angle = q[j]
        value = rows[j, 1] * (rows[j, 0] - angle) - rows[j, 2] * v[j]
        value += amplitude * math.exp(min(rate * (rows[j, 3] - angle), 50.0))
        value -= amplitude * math.exp(min(rate * (angle - rows[j, 4]), 50.0))
        out[j] = value


@njit(cache=True)
def voluntary_torque(rows, gain: float, q, v, q_goal, v_goal, gravity, out) -> None:  # noqa: ANN001
    """Voluntary muscle torque per joint (:mod:`exo_vsa.patients.voluntary`) into ``out``.

    Args:
        rows: (n, 3) per joint: stiffness [N·m/rad], damping [N·m·s/rad], strength [N·m].
        gain: ``1 - impairment`` [-].
        q, v: Joint angles [rad] and rates [rad/s].
        q_goal, v_goal: The intent [rad, rad/s].
        gravity: The arm's own gravity torque the muscles compensate [N·m] (zeros if none).
        out: (n,) written [N·m].
    """
    for j in range(rows.shape[0]):
        value = rows[j, 0] * (q_goal[j] - q[j]) + rows[j, 1] * (v_goal[j] - v[j]) + gravity[j]
        strength = rows[j, 2]
        value = strength if value > strength else (-strength if value < -strength else value)
        out[j] = gain * value
