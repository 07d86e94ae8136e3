"""Critical sections that Ctrl-C (SIGINT) and SIGTERM wait for, then interrupt.

Two places must not be cut in half by a signal: writing a log (a half-replaced file loses the
run) and importing trimesh through yourdfpy (its import guards catch ``BaseException``, so a
Ctrl-C there is swallowed and the import continues as if nothing happened). Inside
:func:`deferred_signals` the two signals are recorded instead of acted on; on leaving, the previous
handlers are put back and each recorded signal is raised again, so ``KeyboardInterrupt`` (or the
caller's own handler, or the default SIGTERM death) happens right after the section.

Python handlers only run in the main thread, so outside it this is a no-op: the section then
relies on its own atomicity (a log save still replaces files by rename).
"""

from __future__ import annotations

import contextlib
import importlib
import signal
import threading
from collections.abc import Iterator
from types import FrameType, ModuleType
from typing import Any

#: The signals a critical section defers.
DEFERRED = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def deferred_signals(reraise: bool = True) -> Iterator[list[int]]:
    """Defer SIGINT and SIGTERM until the block ends; yields the list of signals received.

    Args:
        reraise: Raise the received signals again on leaving (False: absorb them, for a section
            that runs because the process is already stopping, such as saving a partial log).
    """
    received: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield received
        return

    def record(signum: int, frame: FrameType | None) -> None:
        del frame
        if signum not in received:
            received.append(signum)

    previous: dict[int, Any] = {}
    try:
        for deferred in DEFERRED:
            previous[deferred] = signal.signal(deferred, record)
        yield received
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler if handler is not None else signal.SIG_DFL)
        for number in received if reraise else ():
            signal.raise_signal(number)


def import_whole(name: str) -> ModuleType:
    """Import module ``name`` with SIGINT/SIGTERM deferred to the end of the import.

    For modules that (directly or through trimesh) catch ``BaseException`` while importing: a
    Ctrl-C during the import is raised once the import is done instead of being lost.
    """
    with deferred_signals():
        return importlib.import_module(name)
