"""Output files written whole or not at all.

A file an interrupted program leaves behind must be either the old one or the new one, never
half of the new one: :func:`replace_atomically` writes a temporary beside the target (same
folder, so the rename is atomic on POSIX), flushes it, and renames it over the target. The log
(:meth:`exo_vsa.sim.SimLog.save`), the figures (:func:`exo_vsa.plotting.save`) and the HTML
replay (:func:`exo_vsa.viz.write_html_replay`) are written this way.
"""

from __future__ import annotations

import contextlib
import os
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

from exo_vsa.exceptions import OutputError

#: Suffix of the temporaries (a stopped writer may leave one, dot-prefixed, behind).
TMP_SUFFIX = ".tmp"


def replace_atomically(
    target: Path,
    write: Callable[[BinaryIO], object],
    save_id: str | None = None,
    durable: bool = True,
) -> None:
    """Write a temporary next to ``target`` with ``write``, flush it (and fsync it and the
    folder if ``durable``), and rename it over ``target``.

    The data stream to the temporary file (a long log is never held twice in memory).

    Args:
        target: The file to write [path].
        write: Writes the content to the binary handle it is given.
        save_id: Distinguishes concurrent writers' temporaries (default: a fresh one).
        durable: Survive a power loss too (fsync; about a millisecond per file).

    Raises:
        OutputError: The folder could not be written (the temporary is removed).
    """
    target = Path(target)
    stamp = save_id if save_id is not None else uuid.uuid4().hex
    temporary = target.with_name(f".{target.name}.{stamp}{TMP_SUFFIX}")
    try:
        with open(temporary, "wb") as handle:
            write(handle)
            handle.flush()
            if durable:
                os.fsync(handle.fileno())
        os.replace(temporary, target)
        if durable:
            fsync_folder(target.parent)
    except OSError as error:
        with contextlib.suppress(OSError):
            temporary.unlink()
        raise OutputError(target.parent, f"writing {target.name} failed ({error})") from None
    except BaseException:
        with contextlib.suppress(OSError):
            temporary.unlink()
        raise


def fsync_folder(folder: Path) -> None:
    """Make a rename inside ``folder`` durable (POSIX; a no-op where folders cannot be opened)."""
    try:
        descriptor = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(descriptor)
    except OSError:
        pass
    finally:
        os.close(descriptor)


__all__ = ["TMP_SUFFIX", "fsync_folder", "replace_atomically"]
