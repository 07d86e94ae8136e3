"""The matplotlib set-up every plot of the library shares (files only, no screen).

Plots are drawn cheaply (issue 19: a run's default figures took 5.7 s of a 12 s demo):

- long time series are reduced to their per-pixel envelope (:func:`envelope`: the minimum and
  the maximum of each bucket, in time order), so a one-tick peak is still drawn;
- a figure may be laid out by fixed margins in inches (:func:`margins`) instead of
  ``tight_layout``, which draws every text once more to measure it;
- :func:`run_jobs` (and :func:`draw_all`) runs independent figures in forked worker processes
  where the platform forks (Linux) when asked (``exo-vsa demo`` does), one after another
  otherwise.
"""

from __future__ import annotations

import multiprocessing
import sys
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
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
    short. The drawn line reaches every peak of the full series; a bucket with a NaN also keeps
    its first NaN (a gap in the line), beside its extremes."""
    t, y = np.asarray(t), np.asarray(y)
    size = t.shape[0]
    if size <= points:
        return t, y
    width = -(-2 * size // points)
    buckets = size // width
    head = buckets * width
    block = y[:head].reshape(buckets, width)
    gaps = np.isnan(block)
    start = np.arange(buckets) * width
    low = start + np.argmin(np.where(gaps, np.inf, block), axis=1)
    high = start + np.argmax(np.where(gaps, -np.inf, block), axis=1)
    gap = start + np.argmax(gaps, axis=1)  # a bucket's first NaN (where it has one)
    index = np.concatenate([low, high, gap[gaps.any(axis=1)], np.arange(head, size)])
    index = np.unique(index)  # sorted: time order, a sample once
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


class _Failed:
    """A worker's job raised: its error's type and traceback (always picklable, unlike some
    exceptions whose constructors take more than a message)."""

    def __init__(self, error: BaseException) -> None:
        self.kind = type(error).__name__
        self.text = "".join(traceback.format_exception(error))


def _run(index: int) -> Any:
    try:
        return _JOBS[index]()
    except BaseException as error:  # noqa: BLE001 - reported to the parent, which raises
        return _Failed(error)


def run_jobs(jobs: Sequence[Callable[[], Any]], workers: int = 1) -> list[Any]:
    """Run independent output-writing ``jobs`` (figures, a replay) and return their results in
    job order: one after another (``workers`` 1, the default), or in up to ``workers`` forked
    processes where the platform forks (Linux; ``exo-vsa demo`` uses two). Results travel back
    pickled (paths, small records).

    A job that raises in a worker is run once more here, so that its own (typed) error is
    raised in this process; a worker that dies (a crash, the OOM killer) raises
    ``concurrent.futures.process.BrokenProcessPool``.
    """
    global _JOBS
    count = min(workers, len(jobs))
    if count <= 1 or not sys.platform.startswith("linux"):
        return [job() for job in jobs]
    _JOBS = jobs
    try:
        context = multiprocessing.get_context("fork")
        with ProcessPoolExecutor(count, mp_context=context) as pool:
            results = list(pool.map(_run, range(len(jobs))))
    finally:
        _JOBS = ()
    for index, result in enumerate(results):
        if isinstance(result, _Failed):
            results[index] = jobs[index]()  # raises the job's own error here
            raise RuntimeError(f"job {index} failed in a worker, not here:\n{result.text}")
    return results


def draw_all(jobs: Sequence[Callable[[], list[Path]]], workers: int = 1) -> list[Path]:
    """:func:`run_jobs` of figure-drawing ``jobs`` (each returns the paths it wrote): every
    path, in job order."""
    return [path for paths in run_jobs(jobs, workers) for path in paths]


__all__ = ["ENVELOPE_POINTS", "draw_all", "envelope", "margins", "pyplot", "run_jobs", "save"]
