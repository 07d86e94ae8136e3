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


def reproduce(directory: Path, progress: bool | None = None) -> tuple[dict[str, Any], list[Path]]:
    """Run the experiments, write one PNG each and ``directory/metrics.json``.

    Args:
        directory: Output folder (created).
        progress: Show a tqdm bar; default: only when stderr is a terminal.

    Returns:
        ``(metrics, paths written)``.
    """
    directory.mkdir(parents=True, exist_ok=True)
    show = sys.stderr.isatty() if progress is None else progress
    collected: dict[str, Any] = {}
    written: list[Path] = []
    for name, experiment, figures in tqdm(EXPERIMENTS, desc="reproduce", disable=not show):
        metrics, series = experiment()
        collected.update(metrics)
        for figure in figures:
            written.append(figure(series, directory))
        del name
    ordered = {key: collected[key] for key in KEYS}
    path = directory / "metrics.json"
    path.write_text(json.dumps(jsonable(ordered), indent=2, allow_nan=False) + "\n")
    written.append(path)
    return ordered, written
