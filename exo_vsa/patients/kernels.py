"""Compiled per-tick torques of the built-in patient models (numba, no fast-math).

The simulator asks the patient for its joint torques every 1 ms tick; on four joints the
interpreter's per-operation cost dominated these few lines (``bench/tick.py``), so the models
call these functions with their parameter records (SI units, one record per joint, fields by
name: :data:`PASSIVE_JOINT`, :data:`VOLUNTARY_JOINT`).
"""

from __future__ import annotations

import math

from exo_vsa._numba import njit, record_dtype

#: Per joint of the relaxed arm (:mod:`exo_vsa.patients.passive`).
PASSIVE_JOINT = record_dtype(
    [
        ("rest", "f8"),  # [rad]
        ("stiffness", "f8"),  # [N·m/rad]
        ("damping", "f8"),  # [N·m·s/rad]
        ("lower", "f8"),  # end of range [rad]
        ("upper", "f8"),
    ]
)

#: Per joint of the voluntary effort (:mod:`exo_vsa.patients.voluntary`).
VOLUNTARY_JOINT = record_dtype(
    [
        ("stiffness", "f8"),  # [N·m/rad]
        ("damping", "f8"),  # [N·m·s/rad]
        ("strength", "f8"),  # [N·m]
    ]
)


@njit(cache=True)
def passive_torque(rows, amplitude: float, rate: float, q, v, out) -> None:  # noqa: ANN001
    """Relaxed-arm moment per joint (:mod:`exo_vsa.patients.passive`) into ``out`` [N·m].

    Args:
        rows: (n,) :data:`PASSIVE_JOINT` records.
        amplitude: Stop amplitude A [N·m].
        rate: Stop rate B [1/rad].
        q, v: Joint angles [rad] and rates [rad/s] (the first n entries are used).
        out: (n,) written.
    """
    for j in range(rows.shape[0]):
        r, angle = rows[j], q[j]
        value = r.stiffness * (r.rest - angle) - r.damping * v[j]
        value += amplitude * math.exp(min(rate * (r.lower - angle), 50.0))
        value -= amplitude * math.exp(min(rate * (angle - r.upper), 50.0))
        out[j] = value


@njit(cache=True)
def voluntary_torque(rows, gain: float, q, v, q_goal, v_goal, gravity, out) -> None:  # noqa: ANN001
    """Voluntary muscle torque per joint (:mod:`exo_vsa.patients.voluntary`) into ``out``.

    Args:
        rows: (n,) :data:`VOLUNTARY_JOINT` records.
        gain: ``1 - impairment`` [-].
        q, v: Joint angles [rad] and rates [rad/s].
        q_goal, v_goal: The intent [rad, rad/s].
        gravity: The arm's own gravity torque the muscles compensate [N·m] (zeros if none).
        out: (n,) written [N·m].
    """
    for j in range(rows.shape[0]):
        r = rows[j]
        value = r.stiffness * (q_goal[j] - q[j]) + r.damping * (v_goal[j] - v[j]) + gravity[j]
        strength = r.strength
        value = strength if value > strength else (-strength if value < -strength else value)
        out[j] = gain * value
