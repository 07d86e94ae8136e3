"""Validation helpers shared by the patient models (fail early, name the field)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from exo_vsa.exceptions import ParameterError


def per_joint(name: str, values: Sequence[float], minimum: float = 0.0) -> np.ndarray:
    """``values`` as a finite float array with every entry >= ``minimum`` (else ParameterError)."""
    array = np.array(values, dtype=float)
    if array.ndim != 1 or array.size == 0 or not np.isfinite(array).all():
        raise ParameterError(name, values, "a non-empty sequence of finite floats, one per joint")
    if (array < minimum).any():
        raise ParameterError(name, values, f"values >= {minimum}")
    return array


def scalar(name: str, value: float, minimum: float, maximum: float = math.inf) -> float:
    """``value`` as a finite float in [minimum, maximum] (else ParameterError)."""
    number = float(value)
    if not (math.isfinite(number) and minimum <= number <= maximum):
        raise ParameterError(name, value, f"a finite value in [{minimum}, {maximum}]")
    return number


def check_joint_count(name: str, array: np.ndarray, n: int) -> None:
    """Raise ParameterError if a per-joint parameter does not have ``n`` entries."""
    if array.shape != (n,):
        raise ParameterError(name, array.shape, f"({n},): one entry per actuated joint")


def check_state(q: np.ndarray, v: np.ndarray, n: int, name: str = "q") -> None:
    """Raise :class:`ParameterError` unless ``q`` and ``v`` are 1-D with at least ``n`` entries
    (the compiled torque loops read ``n`` of each and do not bounds-check)."""
    if q.ndim != 1 or v.ndim != 1 or q.shape[0] < n or v.shape[0] < n:
        raise ParameterError(
            name, (q.shape, v.shape), f"angles [rad] and rates [rad/s] of >= {n} joints"
        )
