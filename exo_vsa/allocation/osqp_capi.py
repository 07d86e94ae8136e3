"""OSQP's C API, called through ctypes in the library the ``osqp`` wheel already ships.

The ``osqp`` package's extension module (``osqp.ext_builtin``) is a shared library that exports
OSQP's C functions (``osqp_setup``, ``osqp_update_data_mat``, ``osqp_solve``, ...). Calling
them directly skips the binding's per-call work (argument conversion, a new solution array
and an info object per call): about 8 us of the 26 us an update-and-solve of the allocator's
8-variable QP cost through the binding (``bench/allocator.py``). It is the same solver: the
same compiled code, settings and data give the same iterates, bit for bit
(``tests/test_allocator.py``).

The structs below are OSQP 1.x's public types (``osqp_api_types.h``, shipped in the wheel under
``osqp/codegen/codegen_src/inc/public``), with ``OSQPInt`` and ``OSQPFloat`` as the wheel was
built (``OSQP_USE_LONG``, ``OSQP_USE_FLOAT``). :func:`library` checks the layout before it is
used: ``osqp_set_default_settings`` must write OSQP's documented defaults into every field
this module reads or sets, and the library must be double precision; otherwise it returns None
and :class:`~exo_vsa.allocation.osqp_solver.OSQPSolver` uses the binding (the same results,
slower).

Memory safety is the caller's side of the C API: :class:`Engine` checks every array's length,
dtype and contiguity before its address reaches OSQP (a wrong one raises ``ValueError`` here,
as the binding would), and keeps the solver's C memory until :meth:`Engine.close`.
"""

from __future__ import annotations

import ctypes
from functools import cache
from typing import Any

import numpy as np
from osqp import ext_builtin

_INT = ctypes.c_int64 if ext_builtin.OSQP_USE_LONG == 1 else ctypes.c_int32
_FLOAT = ctypes.c_double
_INDEX = np.int64 if ext_builtin.OSQP_USE_LONG == 1 else np.int32
_VOID = ctypes.c_void_p


class _Csc(ctypes.Structure):
    _fields_ = (
        ("m", _INT),
        ("n", _INT),
        ("p", _VOID),
        ("i", _VOID),
        ("x", _VOID),
        ("nzmax", _INT),
        ("nz", _INT),
        ("owned", _INT),
    )


class _Settings(ctypes.Structure):
    _fields_ = (
        ("device", _INT),
        ("linsys_solver", ctypes.c_int),
        ("allocate_solution", _INT),
        ("verbose", _INT),
        ("profiler_level", _INT),
        ("warm_starting", _INT),
        ("scaling", _INT),
        ("polishing", _INT),
        ("rho", _FLOAT),
        ("rho_is_vec", _INT),
        ("sigma", _FLOAT),
        ("alpha", _FLOAT),
        ("cg_max_iter", _INT),
        ("cg_tol_reduction", _INT),
        ("cg_tol_fraction", _FLOAT),
        ("cg_precond", ctypes.c_int),
        ("adaptive_rho", _INT),
        ("adaptive_rho_interval", _INT),
        ("adaptive_rho_fraction", _FLOAT),
        ("adaptive_rho_tolerance", _FLOAT),
        ("max_iter", _INT),
        ("eps_abs", _FLOAT),
        ("eps_rel", _FLOAT),
        ("eps_prim_inf", _FLOAT),
        ("eps_dual_inf", _FLOAT),
        ("scaled_termination", _INT),
        ("check_termination", _INT),
        ("check_dualgap", _INT),
        ("time_limit", _FLOAT),
        ("delta", _FLOAT),
        ("polish_refine_iter", _INT),
    )


class _Info(ctypes.Structure):
    _fields_ = (
        ("status", ctypes.c_char * 32),
        ("status_val", _INT),
        ("status_polish", _INT),
        ("obj_val", _FLOAT),
        ("dual_obj_val", _FLOAT),
        ("prim_res", _FLOAT),
        ("dual_res", _FLOAT),
        ("duality_gap", _FLOAT),
        ("iter", _INT),
        ("rho_updates", _INT),
        ("rho_estimate", _FLOAT),
        ("setup_time", _FLOAT),
        ("solve_time", _FLOAT),
        ("update_time", _FLOAT),
        ("polish_time", _FLOAT),
        ("run_time", _FLOAT),
        ("primdual_int", _FLOAT),
        ("rel_kkt_error", _FLOAT),
    )


class _Solution(ctypes.Structure):
    _fields_ = (("x", _VOID), ("y", _VOID), ("prim_inf_cert", _VOID), ("dual_inf_cert", _VOID))


class _Solver(ctypes.Structure):
    _fields_ = (
        ("settings", ctypes.POINTER(_Settings)),
        ("solution", ctypes.POINTER(_Solution)),
        ("info", ctypes.POINTER(_Info)),
        ("work", _VOID),
    )


#: OSQP 1.x's defaults (``osqp_api_constants.h``) of the fields this module relies on: the
#: layout check of :func:`library`.
_DEFAULTS = {
    "allocate_solution": 1,
    "warm_starting": 1,
    "scaling": 10,
    "polishing": 0,
    "rho": 0.1,
    "sigma": 1e-6,
    "alpha": 1.6,
    "adaptive_rho": 1,
    "max_iter": 4000,
    "eps_abs": 1e-3,
    "eps_rel": 1e-3,
    "eps_prim_inf": 1e-4,
    "eps_dual_inf": 1e-4,
    "check_termination": 25,
    "delta": 1e-6,
    "polish_refine_iter": 3,
}


@cache
def library() -> Any | None:
    """The wheel's OSQP library with its functions' C signatures set, or None when it cannot
    be used safely (single precision, a struct layout that does not read back OSQP's
    defaults, or symbols missing: :class:`~exo_vsa.allocation.osqp_solver.OSQPSolver` then
    uses the binding)."""
    if ext_builtin.OSQP_USE_FLOAT == 1:
        return None
    try:
        lib = ctypes.CDLL(ext_builtin.__file__)
        signatures = {
            "osqp_set_default_settings": (None, [ctypes.POINTER(_Settings)]),
            "osqp_setup": (
                _INT,
                [
                    ctypes.POINTER(ctypes.POINTER(_Solver)),
                    ctypes.POINTER(_Csc),
                    _VOID,
                    ctypes.POINTER(_Csc),
                    _VOID,
                    _VOID,
                    _INT,
                    _INT,
                    ctypes.POINTER(_Settings),
                ],
            ),
            "osqp_update_data_mat": (_INT, [_VOID, _VOID, _VOID, _INT, _VOID, _VOID, _INT]),
            "osqp_update_data_vec": (_INT, [_VOID, _VOID, _VOID, _VOID]),
            "osqp_warm_start": (_INT, [_VOID, _VOID, _VOID]),
            "osqp_solve": (_INT, [_VOID]),
            "osqp_cleanup": (_INT, [_VOID]),
        }
        for name, (restype, argtypes) in signatures.items():
            function = getattr(lib, name)
            function.restype, function.argtypes = restype, argtypes
    except (OSError, AttributeError):
        return None
    settings = _Settings()
    lib.osqp_set_default_settings(ctypes.byref(settings))
    for name, value in _DEFAULTS.items():
        if getattr(settings, name) != value:
            return None
    return lib


def _address(array: np.ndarray, length: int, dtype: type, name: str) -> int:
    """The data address of ``array`` after checking that OSQP may read ``length`` entries of
    ``dtype`` from it (``ValueError`` otherwise, before any C call)."""
    if not (
        isinstance(array, np.ndarray)
        and array.dtype == dtype
        and array.shape == (length,)
        and array.flags.c_contiguous
    ):
        shape = getattr(array, "shape", None)
        raise ValueError(f"{name}: shape {shape}, expected ({length},) of {np.dtype(dtype)}")
    return int(array.ctypes.data)


class Engine:
    """One OSQP solver set up through the C API (module docstring).

    Args:
        p: P's upper triangle ``(values, row indices, column pointers)`` (CSC), (n, n).
        q: Linear cost (n,).
        a: A ``(values, row indices, column pointers)`` (CSC), (m, n).
        lower: Lower bounds (m,).
        upper: Upper bounds (m,).
        settings: OSQP settings by name (the fields of ``OSQPSettings``; booleans as 0/1).

    Raises:
        ValueError: An unknown setting, or an array OSQP cannot read as given.
        RuntimeError: ``osqp_setup`` refused the problem (its exit code).
    """

    def __init__(
        self,
        p: tuple[np.ndarray, np.ndarray, np.ndarray],
        q: np.ndarray,
        a: tuple[np.ndarray, np.ndarray, np.ndarray],
        lower: np.ndarray,
        upper: np.ndarray,
        settings: dict[str, Any],
    ) -> None:
        self.handle: int | None = None
        lib = library()
        if lib is None:
            raise RuntimeError("OSQP's C API is not usable here (osqp_capi.library)")
        self._lib = lib
        n, m = q.shape[0], lower.shape[0]
        self.variables, self.constraints = n, m
        self._keep = [np.ascontiguousarray(x) for x in (q, lower, upper)]
        matrices = []
        for (values, rows, pointers), shape in zip((p, a), ((n, n), (m, n)), strict=True):
            values = np.ascontiguousarray(values, dtype=float)
            rows = np.ascontiguousarray(rows, dtype=_INDEX)
            pointers = np.ascontiguousarray(pointers, dtype=_INDEX)
            self._keep += [values, rows, pointers]
            nonzeros = values.shape[0]
            matrices.append(
                _Csc(
                    shape[0],
                    shape[1],
                    _address(pointers, shape[1] + 1, _INDEX, "column pointers"),
                    _address(rows, nonzeros, _INDEX, "row indices"),
                    _address(values, nonzeros, float, "values"),
                    nonzeros,
                    -1,
                    0,
                )
            )
        self.p_entries, self.a_entries = (matrix.nzmax for matrix in matrices)
        options = _Settings()
        lib.osqp_set_default_settings(ctypes.byref(options))
        names = {field for field, _ in _Settings._fields_}
        for name, value in settings.items():
            if name not in names:
                raise ValueError(f"unknown OSQP setting {name!r}")
            setattr(options, name, type(getattr(options, name))(value))
        solver = ctypes.POINTER(_Solver)()
        code = lib.osqp_setup(
            ctypes.byref(solver),
            ctypes.byref(matrices[0]),
            _address(self._keep[0], n, float, "q"),
            ctypes.byref(matrices[1]),
            _address(self._keep[1], m, float, "l"),
            _address(self._keep[2], m, float, "u"),
            m,
            n,
            ctypes.byref(options),
        )
        if code or not solver:
            if solver:
                lib.osqp_cleanup(solver)
            raise RuntimeError(f"osqp_setup exit code {code}")
        self._solver = solver
        self.handle = ctypes.cast(solver, _VOID).value
        self.info = solver.contents.info.contents  # reads OSQP's memory, no copy
        address = solver.contents.solution.contents.x
        self.x = np.ctypeslib.as_array(ctypes.cast(address, ctypes.POINTER(_FLOAT)), (n,))
        self._zeros = (np.zeros(n), np.zeros(m))
        self._addresses: dict[str, tuple[np.ndarray, int]] = {}

    def _cached(self, array: np.ndarray, length: int, name: str) -> int:
        """:func:`_address`, remembered for the last array passed as ``name`` (the allocator
        passes the same buffers every solve; the reference keeps the address valid)."""
        known = self._addresses.get(name)
        if known is not None and known[0] is array:
            return known[1]
        address = _address(array, length, float, name)
        self._addresses[name] = (array, address)
        return address

    def update_data_mat(self, px: np.ndarray, ax: np.ndarray) -> int:
        """New values of P's and A's entries (all of them, in the set-up pattern's order)."""
        return int(
            self._lib.osqp_update_data_mat(
                self.handle,
                self._cached(px, self.p_entries, "P_x"),
                None,
                self.p_entries,
                self._cached(ax, self.a_entries, "A_x"),
                None,
                self.a_entries,
            )
        )

    def update_data_vec(self, q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> int:
        """New q, l and u."""
        n, m = self.variables, self.constraints
        return int(
            self._lib.osqp_update_data_vec(
                self.handle,
                self._cached(q, n, "q"),
                self._cached(lower, m, "l"),
                self._cached(upper, m, "u"),
            )
        )

    def warm_start_zero(self) -> int:
        """Start the next solve from x = 0, y = 0."""
        x, y = self._zeros
        return int(self._lib.osqp_warm_start(self.handle, x.ctypes.data, y.ctypes.data))

    def solve(self) -> int:
        """Run OSQP; its status is in :attr:`info`, its iterate in :attr:`x` (a view)."""
        return int(self._lib.osqp_solve(self.handle))

    def close(self) -> None:
        """Free OSQP's memory (idempotent)."""
        if self.handle is not None:
            self._lib.osqp_cleanup(self.handle)
            self.handle = None

    def __del__(self) -> None:
        self.close()


__all__ = ["Engine", "library"]
