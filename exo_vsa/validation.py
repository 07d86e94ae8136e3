"""Input checks shared by every layer: fail early with a :class:`ParameterError` naming the
field, the value and the valid range (never ``assert``: asserts vanish under ``-O``).

Real numbers are any :class:`numbers.Real` but ``bool`` (numpy scalars such as ``np.float32``
included); arrays are checked element-wise.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Sequence
from dataclasses import fields
from typing import Any

import numpy as np

from exo_vsa.exceptions import ParameterError

ArrayLike = Any  # float or numpy array; results have the input's shape


def is_real(value: Any) -> bool:
    """Whether ``value`` is a real number (numpy scalars included, ``bool`` excluded)."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def check_finite_fields(
    instance: Any,
    minimum: float = -math.inf,
    names: Iterable[str] | None = None,
    positive: Iterable[str] = (),
) -> None:
    """Check that the dataclass fields ``names`` (default: all) of ``instance`` are finite
    real numbers >= ``minimum``, and those in ``positive`` > 0.

    Raises:
        ParameterError: Naming the first offending field.
    """
    selected = [f.name for f in fields(instance)] if names is None else list(names)
    strict = set(positive)
    for name in [*selected, *(p for p in positive if p not in selected)]:
        value = getattr(instance, name)
        finite = is_real(value) and math.isfinite(value)
        if name in strict:
            if not (finite and value > 0.0):
                raise ParameterError(name, value, "a finite value > 0")
        elif not finite or value < minimum:
            bound = f"a finite value >= {minimum}"
            raise ParameterError(
                name, value, "a finite real number" if minimum == -math.inf else bound
            )


def checked(name: str, value: ArrayLike, low: float, high: float, unit: str) -> np.ndarray:
    """Return ``value`` as a float array after checking it lies in ``[low, high]``.

    Raises:
        ParameterError: If any element is NaN or outside the closed interval.
    """
    array = np.asarray(value, dtype=float)
    if np.isnan(array).any() or (array < low).any() or (array > high).any():
        bad = array[np.isnan(array) | (array < low) | (array > high)].ravel()[0]
        raise ParameterError(name, float(bad), f"a value in [{low!r}, {high!r}] {unit}")
    return array


def like_input(value: ArrayLike, result: np.ndarray) -> ArrayLike:
    """Return ``result`` as a Python float when ``value`` was a scalar."""
    if np.ndim(value) == 0:
        return float(result)
    return result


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
    if not is_real(value):
        raise ParameterError(name, value, f"a finite value in [{minimum}, {maximum}]")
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


__all__ = [
    "ArrayLike",
    "check_finite_fields",
    "check_joint_count",
    "check_state",
    "checked",
    "is_real",
    "like_input",
    "per_joint",
    "scalar",
]
