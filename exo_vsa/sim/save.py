"""Runs that never lose their data: the log is saved however the run ends.

:func:`run_and_save` runs a :class:`~exo_vsa.sim.Simulator` and writes its log to an output folder
(checked writable before the first tick) when the run completes, when it stops on a
:class:`~exo_vsa.exceptions.SimulationError` (the partial log the simulator attaches to the error),
and when anything else stops it (Ctrl-C, SIGTERM turned into an exception by the command line, a
task's bug): then the ticks done so far are logged. A log saved early is marked incomplete
(``metrics["complete"] = False`` and ``metrics["incomplete_reason"]``); the exception is raised
again with the log and the folder attached, as ``error.log`` and ``error.saved_to``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from exo_vsa._signals import deferred_signals
from exo_vsa.exceptions import SimulationError
from exo_vsa.sim.log import SimLog, ensure_writable


def stop_reason(error: BaseException) -> str:
    """Why a run stopped, in words, from the exception that stopped it."""
    if isinstance(error, KeyboardInterrupt):
        return "interrupted (SIGINT, Ctrl-C)"
    text = str(error)
    return f"{type(error).__name__}: {text}" if text else type(error).__name__


def save_partial(log: SimLog | None, out_dir: str | Path, reason: str) -> Path | None:
    """Mark ``log`` incomplete with ``reason`` and save it; return the folder, or None if no log.

    SIGINT and SIGTERM received while it is written are absorbed: the process is already
    stopping, and a second Ctrl-C must not cut the partial log in half.
    """
    if log is None:
        return None
    with deferred_signals(reraise=False):
        log.mark_incomplete(reason)
        log.save(out_dir)
    return Path(out_dir)


def _ticks_so_far(sim: Any, wall_time_s: float, reason: str) -> SimLog | None:
    """The log of the ticks ``sim`` finished, or None when there are none (or it cannot be built).

    The simulator counts a tick only once its rows are written, so an interrupt inside a tick
    leaves that tick out and the rows kept are whole.
    """
    if getattr(sim, "tick", 0) < 1:
        return None
    with deferred_signals(reraise=False):
        try:
            log: SimLog = sim.log(wall_time_s, reason)
        except Exception:  # noqa: BLE001 - the original stop is what the caller must see
            return None
    return log


def run_and_save(
    sim: Any,
    duration: float | None = None,
    out_dir: Any = None,
    before_save: Callable[[SimLog], object] | None = None,
) -> SimLog:
    """Run ``sim`` for ``duration`` [s] (default: its planned one) and save the log in ``out_dir``.

    Args:
        sim: A :class:`~exo_vsa.sim.Simulator`.
        duration: Simulated time [s]; None for the simulator's planned duration.
        out_dir: Output folder (None: nothing is saved); checked writable before the first tick.
        before_save: Called with the completed run's log before it is saved (``exo-vsa demo``
            hands it to its plot workers, which draw while it is written; the log is saved
            even if it raises); not called for a run that stopped early.

    Raises:
        OutputError: ``out_dir`` cannot be written (before any tick).
        SimulationError: The run diverged; its partial log was saved (``error.saved_to``).
        BaseException: Whatever else stopped the run (``KeyboardInterrupt``...), after the ticks
            done so far were saved; ``error.log`` and ``error.saved_to`` (None if nothing was).
            An error after a completed run (in ``before_save`` or the save) carries
            ``error.completed = True``, the whole log and ``saved_to`` (None if the save
            failed).
    """
    out = ensure_writable(out_dir) if out_dir is not None else None
    started = time.perf_counter()
    try:
        log = sim.run(duration)
    except SimulationError as error:
        partial = getattr(error, "log", None)
        error.saved_to = save_partial(partial, out, stop_reason(error)) if out else None  # type: ignore[attr-defined]
        raise
    except BaseException as error:
        reason = stop_reason(error)
        partial = _ticks_so_far(sim, time.perf_counter() - started, reason)
        error.log = partial  # type: ignore[attr-defined]
        error.saved_to = save_partial(partial, out, reason) if out else None  # type: ignore[attr-defined]
        raise
    saved = None
    try:
        try:
            if before_save is not None:
                before_save(log)
        finally:  # the log is saved even if the hook fails
            if out is not None:
                log.save(out)
                saved = out
    except BaseException as error:  # after a completed run: say so, and where its log is
        error.log, error.saved_to, error.completed = log, saved, True  # type: ignore[attr-defined]
        raise
    return log
