"""numba set-up shared by the compiled kernels: exo_vsa's own on-disk cache, and named records.

Cache. numba re-validates a cached function against its own source file only: the simulator's
bank (:mod:`exo_vsa.sim.kernel`) calls the actuator kernels of another file, so an edit there
would leave stale machine code in the callers' caches. exo_vsa's kernels are therefore cached in
a folder named after a hash of every kernel source, ``$XDG_CACHE_HOME/exo_vsa/numba-<hash>``
(default ``~/.cache``); a changed source compiles afresh. The folder is exo_vsa's alone: a cache
locator registered here answers only for functions defined inside this package, so other
libraries' kernels keep numba's own locations (and ``NUMBA_CACHE_DIR``, if the user set it,
applies to them and to ours alike). If the folder cannot be written, numba falls back to its own
locations.

Records. Kernels read named fields, never integer offsets: parameters and states are numpy
structured arrays whose dtype is declared once (:func:`record_dtype`) and filled by one ``pack``
function per parameter dataclass. numba compiles field access to a load at a fixed offset;
with ``NUMBA_DISABLE_JIT=1`` the same code runs as Python on ``np.recarray`` views (attribute
access on the records), which :func:`records` returns in that mode.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from functools import cache
from pathlib import Path
from typing import Any

import numba
import numpy as np
from numba.core import caching

#: Every source whose code a compiled kernel uses (relative to the package).
KERNEL_SOURCES = (
    "actuator/laws.py",
    "actuator/kernels.py",
    "sim/kernel.py",
    "sim/cuffs.py",
    "allocation/envelope.py",
    "allocation/problem.py",
    "actuator/records.py",
    "allocation/damping.py",
    "allocation/kernel.py",
    "allocation/osqp_capi.py",
    "sim/impedance.py",
    "patients/kernels.py",
    "safety/supervisor.py",
    "_numba.py",
)

_PACKAGE = Path(__file__).resolve().parent


def sources_digest() -> str:
    """Hash of :data:`KERNEL_SOURCES` (16 hex digits)."""
    digest = hashlib.sha256()
    digest.update(_osqp_build().encode())  # the OSQP calls are compiled for its build
    for name in KERNEL_SOURCES:
        digest.update(name.encode())
        digest.update((_PACKAGE / name).read_bytes())
    return digest.hexdigest()[:16]


@cache
def _osqp_build() -> str:
    """The installed OSQP's version and integer and float widths (``osqp_capi``'s calls)."""
    try:
        import osqp
        from osqp import ext_builtin
    except ImportError:  # pragma: no cover - osqp is a dependency
        return "no osqp"
    version = getattr(osqp, "__version__", "unknown")
    return f"{version} {ext_builtin.OSQP_USE_LONG} {ext_builtin.OSQP_USE_FLOAT}"


def cache_root() -> Path:
    """exo_vsa's cache folder: ``$NUMBA_CACHE_DIR`` or ``$XDG_CACHE_HOME`` (else ``~/.cache``),
    then ``exo_vsa``; without a home folder ``exo_vsa-<uid>`` in the temporary folder."""
    base = os.environ.get("NUMBA_CACHE_DIR") or os.environ.get("XDG_CACHE_HOME")
    if not base:
        try:
            base = str(Path.home() / ".cache")
        except RuntimeError:  # no home directory: a folder of this user's in the shared one
            user = os.getuid() if hasattr(os, "getuid") else "user"
            return Path(tempfile.gettempdir()) / f"exo_vsa-{user}"
    return Path(base) / "exo_vsa"


def cache_dir() -> Path:
    """The kernels' cache folder for the current sources."""
    return cache_root() / f"numba-{sources_digest()}"


class _ExoVsaCacheLocator(caching.UserProvidedCacheLocator):
    """numba cache locator for functions defined in exo_vsa's own sources only."""

    def __init__(self, py_func: Any, py_file: str) -> None:
        super().__init__(py_func, py_file)
        self._cache_path = str(cache_dir() / self.get_suitable_cache_subpath(py_file))

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> Any:
        try:
            Path(py_file).resolve().relative_to(_PACKAGE)
        except ValueError:
            return None  # not ours: numba's own locators decide
        return caching._SourceFileBackedLocatorMixin.from_function.__func__(  # type: ignore[attr-defined]
            cls, py_func, py_file
        )


if _ExoVsaCacheLocator not in caching.CacheImpl._locator_classes:
    caching.CacheImpl._locator_classes.insert(0, _ExoVsaCacheLocator)

#: ``numba.njit`` (import it from here, so the set-up above runs first).
njit = numba.njit


def cache_is_warm() -> bool:
    """Whether the kernels' cache folder for the current sources holds compiled kernels (a
    first run after an install or an edit compiles them: several seconds, once)."""
    folder = cache_dir()
    return folder.is_dir() and any(folder.rglob("*.nbi"))


def record_dtype(fields: list[tuple[Any, ...]]) -> np.dtype:
    """An aligned structured dtype from ``(name, type[, shape])`` entries."""
    return np.dtype(fields, align=True)


def records(dtype: np.dtype, count: int = 1) -> Any:
    """``count`` zeroed records of ``dtype``: a plain structured array for the compiled kernels,
    an ``np.recarray`` (attribute access on each record) when the JIT is disabled."""
    array = np.zeros(count, dtype=dtype)
    if jit_disabled():
        return array.view(np.recarray)
    return array


def jit_disabled() -> bool:
    """Whether the kernels run as Python (``NUMBA_DISABLE_JIT=1``)."""
    return bool(getattr(numba.config, "DISABLE_JIT", False))


def field_names(dtype: np.dtype) -> tuple[str, ...]:
    """The field names of a record dtype, in order."""
    return tuple(dtype.names or ())


__all__ = [
    "KERNEL_SOURCES",
    "cache_dir",
    "cache_root",
    "cache_is_warm",
    "field_names",
    "jit_disabled",
    "njit",
    "record_dtype",
    "records",
    "sources_digest",
]
