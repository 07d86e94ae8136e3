"""Input checks shared by the actuator's pure functions (floats or numpy arrays)."""

from __future__ import annotations

from typing import Any

import numpy as np

from exo_vsa.exceptions import ParameterError

ArrayLike = Any  # float or numpy array; results have the input's shape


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
