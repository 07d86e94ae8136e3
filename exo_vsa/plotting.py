"""The matplotlib set-up every plot of the library shares (files only, no screen).

Plots are drawn cheaply (issue 19: a run's default figures took 5.7 s of a 12 s demo):

- long time series are reduced to their per-pixel envelope (:func:`envelope`: the minimum and
  the maximum of each bucket, in time order), so a one-tick peak is still drawn;
- a figure may be laid out by fixed margins in inches (:func:`margins`) instead of
  ``tight_layout``, which draws every text once more to measure it;
- :func:`draw_all` draws independent figures in forked worker processes where the platform
  forks (Linux), sequentially elsewhere.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

#: Points kept per line by :func:`envelope`: two per bucket, about one bucket per pixel of a
#: 9-inch figure at 110 dpi.
ENVELOPE_POINTS = 2000


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the Agg (file) backend, imported on first use."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def envelope(
    t: np.ndarray, y: np.ndarray, points: int = ENVELOPE_POINTS
) -> tuple[np.ndarray, np.ndarray]:
    """``(t, y)`` of one series (1-D) reduced to about ``points`` samples: each of
    ``points / 2`` buckets keeps its minimum and its maximum, in time order; unchanged when
    short. The drawn line reaches every peak of the full series; a bucket with a NaN keeps it
    (a gap in the line)."""
    t, y = np.asarray(t), np.asarray(y)
    size = t.shape[0]
    if size <= points:
        return t, y
    width = -(-2 * size // points)
    buckets = size // width
    head = buckets * width
    block = y[:head].reshape(buckets, width)
    gaps = np.isnan(block)
    low = np.argmin(np.where(gaps, np.inf, block), axis=1)
    high = np.argmax(np.where(gaps, -np.inf, block), axis=1)
    low = np.where(gaps.any(axis=1), np.argmax(gaps, axis=1), low)
    start = np.arange(buckets) * width
    index = np.stack([start + np.minimum(low, high), start + np.maximum(low, high)], axis=1)
    index = np.concatenate([index.ravel(), np.arange(head, size)])
    return t[index], y[index]


def margins(
    fig: Any,
    left: float = 1.0,
    right: float = 0.25,
    top: float = 0.55,
    bottom: float = 0.55,
    hspace: float = 0.3,
    wspace: float = 0.75,
) -> None:
    """Lay ``fig`` out by fixed margins in inches (no ``tight_layout``): ``left``, ``right``,
    ``top`` (room for the suptitle), ``bottom`` (the x label) [in]; ``hspace`` and ``wspace``
    between axes [in]."""
    width, height = fig.get_size_inches()
    grid = fig.axes[0].get_subplotspec().get_gridspec() if fig.axes else None
    rows, cols = grid.get_geometry() if grid is not None else (1, 1)
    axes_height = (height - top - bottom - (rows - 1) * hspace) / rows
    axes_width = (width - left - right - (cols - 1) * wspace) / cols
    fig.subplots_adjust(
        left=left / width,
        right=1.0 - right / width,
        top=1.0 - top / height,
        bottom=bottom / height,
        hspace=hspace / max(axes_height, 1e-3),
        wspace=wspace / max(axes_width, 1e-3),
    )


def save(fig: Any, path: Path, dpi: int = 110, caption_lines: int = 0, tight: bool = True) -> Path:
    """Lay out, write ``fig`` to ``path`` (PNG) and close it; returns the path.

    Args:
        caption_lines: Lines of caption text placed at the figure's foot (``fig.text`` at
            y = 0.01); the layout leaves that much room below the axes.
        tight: Lay out by ``tight_layout``; False: the figure is already laid out
            (:func:`margins`).
    """
    if tight:
        bottom = min(0.3, caption_lines * 0.13 / max(fig.get_size_inches()[1], 1.0))
        fig.tight_layout(rect=(0, bottom, 1, 1))
    fig.savefig(path, dpi=dpi)
    pyplot().close(fig)
    return path


#: The jobs of the current :func:`run_jobs` call (read by the forked workers).
_JOBS: Sequence[Callable[[], Any]] = ()


def _run(index: int) -> Any:
    return _JOBS[index]()


def run_jobs(jobs: Sequence[Callable[[], Any]], workers: int | None = None) -> list[Any]:
    """Run independent output-writing ``jobs`` (figures, a replay) and return their results in
    job order; in up to ``workers`` forked processes (default: two, or the CPU count if
    smaller) where the platform forks, else one after another. A job's error is raised here;
    results travel back pickled (paths, small records)."""
    global _JOBS
    count = min(2, os.cpu_count() or 1) if workers is None else workers
    if count <= 1 or len(jobs) <= 1 or not sys.platform.startswith("linux"):
        return [job() for job in jobs]
    _JOBS = jobs
    try:
        with multiprocessing.get_context("fork").Pool(min(count, len(jobs))) as pool:
            return pool.map(_run, range(len(jobs)), chunksize=1)
    finally:
        _JOBS = ()


def draw_all(jobs: Sequence[Callable[[], list[Path]]], workers: int | None = None) -> list[Path]:
    """:func:`run_jobs` of figure-drawing ``jobs`` (each returns the paths it wrote): every
    path, in job order."""
    return [path for paths in run_jobs(jobs, workers) for path in paths]


__all__ = ["ENVELOPE_POINTS", "draw_all", "envelope", "margins", "pyplot", "run_jobs", "save"]
