"""numba set-up shared by the compiled kernels: one on-disk cache per version of their sources.

numba re-validates a cached function against its own source file only, and freezes the globals
it reads (layout indices, constants) at compile time. The simulator's bank
(:mod:`exo_vsa.sim.kernel`) calls the actuator kernels of another file, and the allocator's
kernel reads constants of :mod:`exo_vsa.allocation.problem`: an edit there would leave stale
machine code in the callers' caches. So the cache lives in a folder named after a hash of every
kernel source, ``$XDG_CACHE_HOME/exo_vsa/numba-<hash>`` (default ``~/.cache``); a changed source
compiles afresh. A ``NUMBA_CACHE_DIR`` set by the user wins. If the folder cannot be written,
numba falls back to its own locations.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import numba

#: Every source whose code or constants a compiled kernel uses (relative to the package).
KERNEL_SOURCES = (
    "actuator/kernels.py",
    "sim/kernel.py",
    "allocation/kernel.py",
    "allocation/problem.py",
    "patients/kernels.py",
    "_numba.py",
)


def sources_digest() -> str:
    """Hash of :data:`KERNEL_SOURCES` (16 hex digits)."""
    root = Path(__file__).parent
    digest = hashlib.sha256()
    for name in KERNEL_SOURCES:
        digest.update(name.encode())
        digest.update((root / name).read_bytes())
    return digest.hexdigest()[:16]


def cache_dir() -> Path:
    """The kernels' cache folder for the current sources."""
    base = os.environ.get("XDG_CACHE_HOME")
    if not base:
        try:
            base = str(Path.home() / ".cache")
        except RuntimeError:  # no home directory
            base = tempfile.gettempdir()
    return Path(base) / "exo_vsa" / f"numba-{sources_digest()}"


if not os.environ.get("NUMBA_CACHE_DIR"):
    numba.config.CACHE_DIR = str(cache_dir())  # type: ignore[attr-defined]

#: ``numba.njit`` with the cache above (import it from here, so the set-up runs first).
njit = numba.njit

__all__ = ["KERNEL_SOURCES", "cache_dir", "njit", "sources_digest"]
