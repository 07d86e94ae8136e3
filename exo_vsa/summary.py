"""Metrics in the units a clinician-engineer reads: mm, deg, N·m, N, N·m/deg, J, s.

The library's metrics are SI with the unit in the key (``tracking_rms_hand_m``,
``rom_achieved_deg``, ``interaction_torque_peak_Nm``); :func:`clinical_rows` converts them at
the edge (:mod:`exo_vsa.units`) into ``(quantity, value, unit)`` rows and :func:`text_table` /
:func:`markdown_table` lay rows out. Per-joint lists are shown joint by joint.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

#: Key suffix -> (display unit, factor from the SI value). Longest suffix first.
SUFFIXES: tuple[tuple[str, str, float], ...] = (
    ("_Nm_per_rad", "N·m/deg", math.pi / 180.0),
    ("_N_per_m", "N/m", 1.0),
    ("_rad", "deg", 180.0 / math.pi),
    ("_deg", "deg", 1.0),
    ("_mm", "mm", 1.0),
    ("_Nm", "N·m", 1.0),
    ("_J", "J", 1.0),
    ("_us", "µs", 1.0),
    ("_m", "mm", 1e3),
    ("_N", "N", 1.0),
    ("_s", "s", 1.0),
    ("_rpm", "rpm", 1.0),
    ("_fraction", "%", 100.0),
    ("_ticks", "ticks", 1.0),
    ("_ratio", "-", 1.0),
)
#: Suffixes that stay in the quantity's name (they say what it is, not its unit).
KEEP_SUFFIX = ("_ratio",)

#: The common metrics ``exo-vsa demo`` shows before the task's own, in order.
COMMON = (
    "tracking_rms_joint_rad",
    "tracking_rms_hand_m",
    "interaction_torque_peak_Nm",
    "interaction_torque_rms_Nm",
    "max_deflection_fraction",
    "assistance_ratio",
    "hard_stop_ticks",
    "allocator_failures",
    "real_time_factor",
)


def number(value: float) -> str:
    """A readable number: 3 significant digits, no exponent below 1e6."""
    if not math.isfinite(value):
        return "inf" if value > 0 else ("-inf" if value < 0 else "nan")
    if value == 0.0:
        return "0"
    if abs(value) >= 1000.0 and abs(value) < 1e6:
        return f"{value:.0f}"
    return f"{value:.3g}"


def clinical(key: str, value: Any) -> tuple[str, str, str]:
    """One metric as ``(quantity, value text, unit)`` (lists joined with " / ")."""
    label, unit, factor = key, "", 1.0
    for suffix, shown, scale in SUFFIXES:
        if key.endswith(suffix):
            label = key if suffix in KEEP_SUFFIX else key[: -len(suffix)]
            unit, factor = shown, scale
            break
    if key == "real_time_factor":
        unit = "x"
    if value is None:
        text = "-"
    elif isinstance(value, bool):
        text = "yes" if value else "no"
    elif isinstance(value, (int, float)):
        text = number(float(value) * factor)
    elif isinstance(value, (list, tuple)):
        text = " / ".join("-" if v is None else number(float(v) * factor) for v in value)
    else:
        text = str(value)
    return label.replace("_", " "), text, unit


def clinical_rows(metrics: dict[str, Any], keys: Iterable[str]) -> list[tuple[str, str, str]]:
    """Rows for those of ``keys`` present in ``metrics`` (each once, in order)."""
    seen: list[str] = []
    for key in keys:
        if key in metrics and key not in seen:
            seen.append(key)
    return [clinical(key, metrics[key]) for key in seen]


def text_table(rows: Sequence[Sequence[str]], headers: Sequence[str] | None = None) -> str:
    """Rows as aligned plain-text columns (numbers right-aligned), optional header line."""
    body = [list(r) for r in rows]
    table = [list(headers)] + body if headers else body
    if not table:
        return ""
    widths = [max(len(row[i]) for row in table) for i in range(len(table[0]))]
    lines = []
    for index, row in enumerate(table):
        cells = []
        for i, cell in enumerate(row):
            numeric = index > 0 or not headers
            numeric = numeric and i > 0 and _is_number(cell)
            cells.append(cell.rjust(widths[i]) if numeric else cell.ljust(widths[i]))
        lines.append("  ".join(cells).rstrip())
        if headers and index == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)


def _is_number(cell: str) -> bool:
    try:
        float(cell.split(" / ")[0])
    except ValueError:
        return False
    return True


def markdown_table(rows: Sequence[Sequence[str]], headers: Sequence[str]) -> str:
    """Rows as a GitHub Markdown table."""
    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)
