"""Unit conversions used only at the edges (reports, plots, command line).

Inside the library everything is SI: m, rad, N·m, N·m/rad, s.
"""

from __future__ import annotations

import math
from typing import Any

#: One N·m/deg expressed in N·m/rad.
NM_PER_DEG_IN_NM_PER_RAD = 180.0 / math.pi
#: One millimetre in metres.
MM = 1e-3


def to_nm_per_deg(stiffness: float) -> float:
    """N·m/rad -> N·m/deg (the paper's stiffness unit)."""
    return stiffness * math.pi / 180.0


def to_mm(length: float) -> float:
    """m -> mm (the paper's length unit)."""
    return length / MM


def rad_per_s_to_rpm(rate: float) -> float:
    """rad/s -> rpm."""
    return rate * 60.0 / (2.0 * math.pi)


def jsonable(value: Any) -> Any:
    """Return ``value`` with every non-finite float replaced by ``None`` (JSON ``null``).

    JSON has no Infinity or NaN; an unbounded value (e.g. the rigid end's stiffness) is written
    as ``null``. Tuples and numpy arrays become lists, numpy scalars become Python numbers.
    """
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if hasattr(value, "tolist"):
        return jsonable(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
