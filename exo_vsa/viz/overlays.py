"""Overlay geometry as pure functions of the logged state (no meshcat here).

- :func:`stiffness_ellipsoid`: the hand's Cartesian stiffness ellipsoid. Its axes are the
  eigenvectors of the (symmetric part of the) achieved 3x3 stiffness [N/m] and each radius
  grows with the **logarithm of the stiffness** along that axis (:func:`log_radius`:
  ``radius = metres_per_decade * log10(1 + k / STIFFNESS_UNIT)``, 5 cm per decade above
  10 N/m: 100 N/m draws 5.2 cm, 1000 N/m 10 cm, 10^4 N/m 15 cm), so a long axis means a stiff
  direction and an allocator's 10^4-10^5 N/m radial stiffness no longer draws a cigar.
  ``scale="linear"`` keeps the proportional radius (``metres_per_stiffness * k``). Radii above
  ``max_radius`` are clipped and the record says so; a matrix with a non-finite entry or a
  negative eigenvalue gives an invalid record (drawn hidden), never an exception mid-replay.
- :func:`stiffness_colour`: joint stiffness [N·m/rad] to RGB on a log scale between a minimum and
  a maximum (pale yellow = compliant, orange = middle, dark red = stiff).
- :func:`torque_bar_length`: spring torque [N·m] to a signed bar length [m].
- :func:`hand_path`: a reference hand path (N, 3) [m] as a decimated polyline without NaN rows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from exo_vsa.exceptions import ParameterError

#: Linear ellipsoid scale [m per N/m] (``scale="linear"``): 1000 N/m draws a 0.1 m radius.
METRES_PER_STIFFNESS = 1e-4
#: Log ellipsoid scale (the default): radius per decade of stiffness [m].
METRES_PER_DECADE = 0.05
#: Stiffness [N/m] below which the log radius shrinks to zero (``log10(1 + k / unit)``).
STIFFNESS_UNIT = 10.0
#: Default cap of an ellipsoid radius [m], about an upper arm's length.
MAX_ELLIPSOID_RADIUS = 0.3
#: Default joint-stiffness colour range [N·m/rad]: the DSO-VSA's stiffness law with the default
#: parameters gives 1 N·m/rad near 11 mm of pivot and 1000 N·m/rad near 52 mm (of a 60 mm stroke).
STIFFNESS_COLOUR_RANGE = (1.0, 1000.0)
#: Default torque bar scale [m per N·m]: 10 N·m draws 0.1 m.
METRES_PER_NEWTON_METRE = 0.01
#: Default cap of a torque bar [m].
MAX_BAR_LENGTH = 0.25

# Colour stops (pale yellow, orange, dark red): a sequential map that stands out against
# meshcat's blue sky and the exoskeleton's blue actuator cylinders (a blue end would vanish
# into them), darker meaning stiffer.
_STOPS = np.array([[1.0, 0.95, 0.55], [0.96, 0.52, 0.10], [0.55, 0.0, 0.08]])


@dataclass(frozen=True)
class Ellipsoid:
    """A stiffness ellipsoid (the record :func:`stiffness_ellipsoid` returns).

    Attributes:
        axes: (3, 3) unit eigenvectors as columns, a right-handed rotation (det = +1).
        eigenvalues: (3,) stiffness along each axis [N/m], ascending.
        radii: (3,) drawn radius along each axis [m] (after clipping).
        valid: False when the matrix had a non-finite entry or a negative eigenvalue.
        clipped: True when at least one radius was capped at ``max_radius``.
        reason: Why the record is invalid (empty when valid).
    """

    axes: np.ndarray
    eigenvalues: np.ndarray
    radii: np.ndarray
    valid: bool
    clipped: bool
    reason: str = ""


def log_radius(
    stiffness: np.ndarray | float, metres_per_decade: float = METRES_PER_DECADE
) -> np.ndarray:
    """Return the drawn radius [m] of a stiffness [N/m] on the log scale (module docstring).

    ``metres_per_decade * log10(1 + k / STIFFNESS_UNIT)``: 0 at 0, monotonic, one
    ``metres_per_decade`` more for every tenfold stiffness above ~100 N/m.
    """
    values = np.maximum(np.asarray(stiffness, dtype=float), 0.0)
    return metres_per_decade * np.log10(1.0 + values / STIFFNESS_UNIT)


def stiffness_ellipsoid(
    stiffness: np.ndarray,
    metres_per_stiffness: float = METRES_PER_STIFFNESS,
    max_radius: float = MAX_ELLIPSOID_RADIUS,
    scale: str = "log",
) -> Ellipsoid:
    """Return the ellipsoid of a 3x3 Cartesian stiffness: axes = eigenvectors, radii grow with
    the stiffness along each axis (log scale by default, see :func:`log_radius`).

    Args:
        stiffness: (3, 3) achieved Cartesian stiffness at the hand [N/m]; its symmetric part
            ``(K + K^T) / 2`` is decomposed (the antisymmetric part stores no energy).
        metres_per_stiffness: Radius per unit stiffness [m / (N/m)], > 0 (``scale="linear"``).
        max_radius: Largest drawn radius [m], > 0; larger radii are capped and flagged.
        scale: ``"log"`` (radius = :func:`log_radius`) or ``"linear"`` (radius ∝ stiffness).

    Raises:
        ParameterError: ``stiffness`` is not 3x3, a scale is not positive or ``scale`` is
            unknown.
    """
    if scale not in ("log", "linear"):
        raise ParameterError("scale", scale, "'log' or 'linear'")
    matrix = np.asarray(stiffness, dtype=float)
    if matrix.shape != (3, 3):
        raise ParameterError("stiffness", matrix.shape, "a (3, 3) matrix [N/m]")
    if not metres_per_stiffness > 0:
        raise ParameterError("metres_per_stiffness", metres_per_stiffness, "> 0 [m/(N/m)]")
    if not max_radius > 0:
        raise ParameterError("max_radius", max_radius, "> 0 [m]")
    if not np.all(np.isfinite(matrix)):
        nan3 = np.full(3, np.nan)
        return Ellipsoid(np.eye(3), nan3, np.zeros(3), False, False, "non-finite stiffness entry")
    eigenvalues, axes = np.linalg.eigh(0.5 * (matrix + matrix.T))
    if np.linalg.det(axes) < 0.0:
        axes[:, 2] = -axes[:, 2]  # same eigenvectors, now a proper rotation
    if eigenvalues[0] < 0.0:
        reason = f"negative eigenvalue {eigenvalues[0]:.6g} N/m (not positive semidefinite)"
        return Ellipsoid(axes, eigenvalues, np.zeros(3), False, False, reason)
    radii = metres_per_stiffness * eigenvalues if scale == "linear" else log_radius(eigenvalues)
    clipped = bool(np.any(radii > max_radius))
    return Ellipsoid(axes, eigenvalues, np.minimum(radii, max_radius), True, clipped)


def stiffness_fraction(stiffness: float, k_min: float, k_max: float) -> float:
    """Return where ``stiffness`` sits on a log scale between ``k_min`` and ``k_max``, in [0, 1].

    Values outside the range (including 0 and inf) saturate at 0 or 1; NaN gives NaN.

    Args:
        stiffness: Joint stiffness [N·m/rad].
        k_min: Stiffness drawn at 0 [N·m/rad], > 0.
        k_max: Stiffness drawn at 1 [N·m/rad], > k_min.
    """
    if not 0 < k_min < k_max < math.inf:
        raise ParameterError("k_min, k_max", (k_min, k_max), "0 < k_min < k_max < inf [N·m/rad]")
    if math.isnan(stiffness):
        return math.nan
    if stiffness <= k_min:
        return 0.0
    if stiffness >= k_max:
        return 1.0
    return math.log(stiffness / k_min) / math.log(k_max / k_min)


def colour_at(fraction: float) -> tuple[float, float, float]:
    """Return the RGB colour in [0, 1] of a fraction in [0, 1] (NaN: black)."""
    if math.isnan(fraction):
        return (0.0, 0.0, 0.0)
    x = min(max(fraction, 0.0), 1.0) * (len(_STOPS) - 1)
    i = min(int(x), len(_STOPS) - 2)
    r, g, b = _STOPS[i] + (x - i) * (_STOPS[i + 1] - _STOPS[i])
    return (float(r), float(g), float(b))


def stiffness_colour(
    stiffness: float,
    k_min: float = STIFFNESS_COLOUR_RANGE[0],
    k_max: float = STIFFNESS_COLOUR_RANGE[1],
) -> tuple[float, float, float]:
    """Return the RGB colour of a joint stiffness [N·m/rad] on a log scale (pale yellow ->
    orange -> dark red).

    Args:
        stiffness: Joint stiffness [N·m/rad]; outside [k_min, k_max] the colour saturates.
        k_min: Stiffness drawn pale yellow [N·m/rad].
        k_max: Stiffness drawn dark red [N·m/rad].
    """
    return colour_at(stiffness_fraction(stiffness, k_min, k_max))


def torque_bar_length(
    torque: float,
    metres_per_newton_metre: float = METRES_PER_NEWTON_METRE,
    max_length: float = MAX_BAR_LENGTH,
) -> tuple[float, bool]:
    """Return the signed bar length [m] of a spring torque [N·m] and whether it was capped.

    The bar points one way for a positive torque and the other way for a negative one (the
    replay draws it out of the joint's ring, in the ring's plane).
    NaN gives ``(0.0, True)`` (nothing drawn, flagged).
    """
    if math.isnan(torque):
        return 0.0, True
    length = metres_per_newton_metre * torque
    if abs(length) > max_length:
        return math.copysign(max_length, length), True
    return length, False


def hand_path(points: np.ndarray, max_points: int = 2000) -> np.ndarray:
    """Return a reference path (N, 3) [m] as at most ``max_points`` finite rows, in order.

    Raises:
        ParameterError: ``points`` is not (N, 3).
    """
    array = np.asarray(points, dtype=float)
    if array.ndim != 2 or array.shape[1] != 3:
        raise ParameterError("hand_reference", array.shape, "an (N, 3) array [m]")
    finite = array[np.all(np.isfinite(array), axis=1)]
    if len(finite) > max_points:
        keep = np.unique(np.linspace(0, len(finite) - 1, max_points).round().astype(int))
        finite = finite[keep]
    return finite
