"""What the command line does when a run is stopped: SIGTERM as an exception, and telling where
the partial log went.

Python turns Ctrl-C (SIGINT) into ``KeyboardInterrupt``; :func:`sigterm_raises` does the same for
SIGTERM with :class:`Terminated`, so both unwind through ``finally`` blocks (the viewer's server is
stopped) and through :func:`~exo_vsa.sim.save.run_and_save` (the partial log is saved). The entry
point turns them into the shell's exit codes, 128 + the signal number: 130 and 143.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from types import FrameType
from typing import Any

from exo_vsa.sim.log import LOG_FILE, SimLog
from exo_vsa.sim.save import run_and_save, stop_reason

#: Exit codes of a run stopped by a signal (128 + signal number, as a shell reports it).
EXIT_SIGINT, EXIT_SIGTERM = 128 + signal.SIGINT, 128 + signal.SIGTERM


class Terminated(BaseException):
    """SIGTERM was received (a ``BaseException``, like ``KeyboardInterrupt``: no ``except
    Exception`` swallows it)."""

    def __str__(self) -> str:
        return "SIGTERM received"


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    del signum, frame
    raise Terminated


@contextlib.contextmanager
def sigterm_raises() -> Iterator[None]:
    """Within the block, SIGTERM raises :class:`Terminated` (unless SIGTERM is ignored)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGTERM)
    if previous != signal.SIG_DFL:  # ignored, or someone else's handler: leave it
        yield
        return
    signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def run_reporting(
    sim: Any,
    duration: float | None,
    out_dir: Path,
    before_save: Callable[[SimLog], object] | None = None,
) -> SimLog:
    """:func:`~exo_vsa.sim.save.run_and_save`, saying on stderr where a partial log was saved."""
    try:
        return run_and_save(sim, duration, out_dir, before_save)
    except BaseException as error:
        saved = getattr(error, "saved_to", None)
        log = getattr(error, "log", None)
        reason = stop_reason(error)
        if getattr(error, "completed", False):  # the run ended; its hand-over or save did not
            where = f"its log is in {Path(saved) / LOG_FILE}" if saved else "its log was not saved"
            print(f"exo-vsa: the run completed, then {reason}; {where}", file=sys.stderr)
        elif saved is not None and log is not None:
            end = float(log.t[-1]) if len(log) else 0.0
            print(
                f"exo-vsa: run stopped at t = {end:.3f} s ({reason}); the partial log, marked "
                f"incomplete, is in {Path(saved) / LOG_FILE}",
                file=sys.stderr,
                flush=True,
            )
        else:
            print(
                f"exo-vsa: run stopped ({reason}) before any tick: nothing saved", file=sys.stderr
            )
        raise
