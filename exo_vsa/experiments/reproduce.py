"""Run every re-created experiment, write the figures and ``metrics.json``."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from tqdm import tqdm

from exo_vsa.experiments import paper, plots
from exo_vsa.units import jsonable

#: (name, experiment, plot functions) in the order of ``metrics.json``.
EXPERIMENTS: list[tuple[str, Callable[[], Any], list[Callable[[dict, Path], Path]]]] = [
    ("calibration", paper.calibration, [plots.stiffness_law, plots.calibration]),
    ("stiffness_regulation", paper.stiffness_regulation, [plots.stiffness_regulation]),
    ("torque_control", paper.torque_control, [plots.torque_control]),
    ("decoupling", paper.decoupling, [plots.decoupling]),
    ("load_sharing", paper.load_sharing, [plots.load_sharing]),
    ("nominal", paper.nominal, [plots.nominal]),
]

#: The keys of ``metrics.json`` in order (issue 3).
KEYS = [
    "stiffness_law",
    "calibration",
    "stiffness_regulation",
    "torque_control",
    "decoupling",
    "load_sharing",
    "nominal",
]


#: Columns of the comparison with the paper.
HEADERS = ("experiment", "quantity", "simulated", "reference", "source", "unit")
#: The paper's Table I figures the experiments measure (reference section 5).
TABLE_I = {"nominal_torque_Nm": 55.7, "nominal_speed_rpm": 43.0, "stiffness_variation_time_s": 0.82}


def comparison_rows(metrics: dict[str, Any], stroke_time_s: float | None) -> list[tuple[str, ...]]:
    """Each experiment's figures beside the paper's (Table I, or the law or ratio the paper
    states; "-" where the paper gives no figure), as text rows under :data:`HEADERS`."""
    from exo_vsa.actuator import DSOVSAParams, vsm
    from exo_vsa.summary import number
    from exo_vsa.units import to_nm_per_deg

    params = DSOVSAParams()

    def law(pivot: float) -> float:
        return to_nm_per_deg(float(vsm.stiffness(params, pivot)))

    def value(x: Any) -> str:
        return "-" if x is None else number(float(x))

    m = metrics
    rows: list[tuple[str, str, Any, Any, str, str]] = [
        (
            "stiffness law",
            "stiffness at 30 mm",
            m["stiffness_law"]["at_30mm_Nm_per_deg"],
            law(0.030),
            "stiffness law",
            "N·m/deg",
        ),
        (
            "stiffness law",
            "stiffness at 45 mm",
            m["stiffness_law"]["at_45mm_Nm_per_deg"],
            law(0.045),
            "stiffness law",
            "N·m/deg",
        ),
        (
            "calibration",
            "max error vs the law",
            100.0 * m["calibration"]["max_rel_error"],
            None,
            "",
            "%",
        ),
        (
            "stiffness regulation",
            "sine RMS error",
            m["stiffness_regulation"]["sine_rms_error_mm"],
            None,
            "",
            "mm",
        ),
        (
            "stiffness regulation",
            "0 -> 60 mm rise time (90 %)",
            m["stiffness_regulation"]["step_rise_time_s"],
            TABLE_I["stiffness_variation_time_s"],
            "Table I",
            "s",
        ),
        ("stiffness regulation", "full stroke time", stroke_time_s, None, "", "s"),
    ]
    for name, entry in m["torque_control"].items():
        label = f"torque control ({entry['pivot_mm']} mm)"
        rows += [
            (label, "7 N·m sine RMS error", entry["sine_rms_error_Nm"], None, "", "N·m"),
            (label, "7 N·m step rise time", entry["step_rise_time_s"], None, "", "s"),
            (label, "7 N·m step fall time", entry["step_fall_time_s"], None, "", "s"),
        ]
        del name
    decoupling = m["decoupling"]
    rows += [
        (
            "decoupling",
            "pivot std (DSO-VSA)",
            decoupling["dso_vsa"]["pivot_std_mm"],
            decoupling["coupled"]["pivot_std_mm"],
            "coupled VSA, simulated",
            "mm",
        ),
        (
            "decoupling",
            "torque RMS error (DSO-VSA)",
            decoupling["dso_vsa"]["torque_rms_error_Nm"],
            decoupling["coupled"]["torque_rms_error_Nm"],
            "coupled VSA, simulated",
            "N·m",
        ),
        (
            "load sharing",
            "ring : sun torque",
            m["load_sharing"]["ring_to_sun_torque_ratio"],
            2.0,
            "R : r",
            "-",
        ),
        (
            "nominal",
            "torque (rigid, held)",
            m["nominal"]["torque_Nm"],
            TABLE_I["nominal_torque_Nm"],
            "Table I",
            "N·m",
        ),
        (
            "nominal",
            "speed (unloaded)",
            m["nominal"]["speed_rpm"],
            TABLE_I["nominal_speed_rpm"],
            "Table I",
            "rpm",
        ),
    ]
    return [(e, q, value(sim), value(ref), src, unit) for e, q, sim, ref, src, unit in rows]


def reproduce_with_table(
    directory: Path, progress: bool | None = None
) -> tuple[dict[str, Any], list[tuple[str, ...]], list[Path]]:
    """Run the experiments, write one PNG each, ``directory/metrics.json`` and
    ``directory/reproduce.md`` (the comparison with the paper).

    Args:
        directory: Output folder (created).
        progress: Show a tqdm bar; default: only when stderr is a terminal.

    Returns:
        ``(metrics, comparison rows under HEADERS, paths written)``.
    """
    from exo_vsa.summary import markdown_table

    directory.mkdir(parents=True, exist_ok=True)
    show = sys.stderr.isatty() if progress is None else progress
    collected: dict[str, Any] = {}
    written: list[Path] = []
    stroke_time: float | None = None
    for name, experiment, figures in tqdm(EXPERIMENTS, desc="reproduce", disable=not show):
        metrics, series = experiment()
        collected.update(metrics)
        if name == "stiffness_regulation":
            stroke_time = series.get("stroke_time_s")
        for figure in figures:
            written.append(figure(series, directory))
    ordered = {key: collected[key] for key in KEYS}
    path = directory / "metrics.json"
    path.write_text(json.dumps(jsonable(ordered), indent=2, allow_nan=False) + "\n")
    written.append(path)
    rows = comparison_rows(ordered, stroke_time)
    markdown = directory / "reproduce.md"
    markdown.write_text(
        "# DSO-VSA experiments re-run in simulation\n\n"
        "Each experiment's figure beside the paper's: Table I where it gives one, else the\n"
        "stiffness law or the gear ratio it states; '-' where the paper gives no figure.\n\n"
        + markdown_table(rows, HEADERS)
        + "\n"
    )
    written.append(markdown)
    return ordered, rows, written


def reproduce(directory: Path, progress: bool | None = None) -> tuple[dict[str, Any], list[Path]]:
    """Run the experiments, write one PNG each, ``directory/metrics.json`` and
    ``directory/reproduce.md``; returns ``(metrics, paths written)``
    (:func:`reproduce_with_table` also returns the comparison rows)."""
    metrics, _, written = reproduce_with_table(directory, progress)
    return metrics, written
