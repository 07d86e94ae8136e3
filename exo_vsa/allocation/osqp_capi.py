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
import osqp
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic
from osqp import ext_builtin

from exo_vsa._numba import jit_disabled, njit, record_dtype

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


#: Where compiled code reads OSQP's info struct (:attr:`Engine.info_layout`): word indices of
#: the status value and the iteration count, real indices of the objective and the update and
#: solve times [s], and OSQP_SOLVED's value.
INFO_LAYOUT = record_dtype(
    [
        ("status", "i8"),
        ("iterations", "i8"),
        ("objective", "i8"),
        ("update_time", "i8"),
        ("solve_time", "i8"),
        ("solved", "i8"),
    ]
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


#: The settings struct is filled by OSQP into a buffer this many times its size here, so that
#: a later OSQP with a longer struct cannot write past it before the layout check runs.
_SETTINGS_SLACK = 4


@cache
def library() -> Any | None:
    """The wheel's OSQP library with its functions' C signatures set, or None when it cannot
    be used safely (not OSQP 1.x, single precision, a struct layout that does not read back
    OSQP's defaults, or symbols missing: :class:`~exo_vsa.allocation.osqp_solver.OSQPSolver`
    then uses the binding). Loaded as a ``ctypes.PyDLL``: calls keep the GIL (they are a few
    microseconds) and cost less than ``CDLL``'s."""
    if ext_builtin.OSQP_USE_FLOAT == 1:
        return None
    try:
        lib = ctypes.PyDLL(ext_builtin.__file__)
        lib.osqp_version.restype, lib.osqp_version.argtypes = ctypes.c_char_p, []
        if not lib.osqp_version().startswith(b"1."):
            return None
        signatures = {
            "osqp_set_default_settings": (None, [_VOID]),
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
                    _VOID,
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
    settings = default_settings(lib)
    for name, value in _DEFAULTS.items():
        if getattr(settings, name) != value:
            return None
    return lib


def default_settings(lib: Any) -> Any:
    """OSQP's default settings, written by ``osqp_set_default_settings`` into a buffer with
    slack (:data:`_SETTINGS_SLACK`), read through this module's struct."""
    buffer = ctypes.create_string_buffer(ctypes.sizeof(_Settings) * _SETTINGS_SLACK)
    lib.osqp_set_default_settings(ctypes.addressof(buffer))
    settings = _Settings.from_buffer(buffer)
    return settings


def compiled_calls() -> bool:
    """Whether compiled code may call OSQP (:func:`update_and_solve`): the C API checks out,
    the JIT is on, and ``OSQPInt`` is the 32-bit ``int`` its call sites are compiled for."""
    return library() is not None and not jit_disabled() and ext_builtin.OSQP_USE_LONG == 0


def _c_call(kinds: str) -> Any:
    """A numba intrinsic calling the C function at an address (an int) with arguments of
    ``kinds`` (``p``: a pointer passed as an int, ``i``: a 32-bit ``OSQPInt``) and an
    ``OSQPInt`` result: OSQP's functions from compiled code without Python in between."""
    c_types = {"p": ir.IntType(8).as_pointer(), "i": ir.IntType(32)}
    nb_types = {"p": types.intp, "i": types.int32}

    def typer(typingctx: Any, address: Any, *args: Any) -> Any:
        if not all(isinstance(t, types.Integer) for t in (address, *args)):
            return None  # addresses and OSQPInts only: nothing else is cast to a pointer
        signature = types.int32(types.intp, *[nb_types[k] for k in kinds])  # type: ignore[call-overload]

        def codegen(context: Any, builder: Any, sig: Any, values: Any) -> Any:
            function_type = ir.FunctionType(ir.IntType(32), [c_types[k] for k in kinds])
            function = builder.inttoptr(values[0], function_type.as_pointer())
            arguments = [  # pointers from their int addresses; ints are int32 already
                builder.inttoptr(v, c_types[k]) if k == "p" else v
                for k, v in zip(kinds, values[1:], strict=True)
            ]
            return builder.call(function, arguments)

        return signature, codegen

    return typer


# fixed arities (numba's intrinsic typer takes positional arguments)
def _typer_p(typingctx, address, a):  # noqa: ANN001, ANN202
    return _c_call("p")(typingctx, address, a)


def _typer_ppp(typingctx, address, a, b, c):  # noqa: ANN001, ANN202
    return _c_call("ppp")(typingctx, address, a, b, c)


def _typer_pppp(typingctx, address, a, b, c, d):  # noqa: ANN001, ANN202
    return _c_call("pppp")(typingctx, address, a, b, c, d)


def _typer_mat(typingctx, address, a, b, c, d, e, f, g):  # noqa: ANN001, ANN202
    return _c_call("pppippi")(typingctx, address, a, b, c, d, e, f, g)


_call_p: Any = intrinsic(_typer_p)
_call_ppp: Any = intrinsic(_typer_ppp)
_call_pppp: Any = intrinsic(_typer_pppp)
_call_mat: Any = intrinsic(_typer_mat)

#: Entries of :attr:`Engine.calls`, the int64 array compiled code drives OSQP with: the solver's
#: address, the C functions' addresses, then the problem's sizes (P's and A's entries,
#: variables, constraints).
HANDLE, UPDATE_MAT, UPDATE_VEC, WARM_START, SOLVE, P_ENTRIES, A_ENTRIES, VARIABLES, ROWS = range(9)
#: Exit code :func:`update_and_solve` returns when a buffer's length is not the problem's
#: (nothing reaches OSQP).
SIZE_MISMATCH = -1


@njit(cache=True)
def update_and_solve(calls, px, ax, q, lower, upper, zero_x, zero_y, cold: bool):  # noqa: ANN001, ANN201
    """OSQP's update of all of P's and A's values and of q, l, u, a warm start from zero if
    ``cold``, and the solve, from compiled code (the same C calls as :class:`Engine`'s
    methods) on the solver ``calls`` describes (:attr:`Engine.calls`), after checking the
    buffers' lengths against its sizes.

    Returns:
        ``(code, stage)``: the first non-zero exit code (:data:`SIZE_MISMATCH` for a wrong
        length) and the call that gave it (0 update, 1 warm start, 2 solve), or ``(0, 2)``.
    """
    n, m = calls[VARIABLES], calls[ROWS]
    if (
        px.shape[0] != calls[P_ENTRIES]
        or ax.shape[0] != calls[A_ENTRIES]
        or q.shape[0] != n
        or zero_x.shape[0] != n
        or lower.shape[0] != m
        or upper.shape[0] != m
        or zero_y.shape[0] != m
    ):
        return SIZE_MISMATCH, 0
    solver = calls[HANDLE]
    code = _call_mat(
        calls[UPDATE_MAT],
        solver,
        px.ctypes.data,
        0,
        np.int32(px.shape[0]),
        ax.ctypes.data,
        0,
        np.int32(ax.shape[0]),
    )
    if code == 0:
        code = _call_pppp(
            calls[UPDATE_VEC], solver, q.ctypes.data, lower.ctypes.data, upper.ctypes.data
        )
    if code != 0:
        return code, 0
    if cold:
        code = _call_ppp(calls[WARM_START], solver, zero_x.ctypes.data, zero_y.ctypes.data)
        if code != 0:
            return code, 1
    return _call_p(calls[SOLVE], solver), 2


def _address(array: np.ndarray, length: int, dtype: type, name: str) -> int:
    """The data address of ``array`` after checking that OSQP may read ``length`` entries of
    ``dtype`` from it (``ValueError`` otherwise, before any C call)."""
    if not (
        isinstance(array, np.ndarray)
        and array.dtype == dtype
        and array.shape == (length,)
        and array.flags.c_contiguous
        and array.flags.aligned
    ):
        shape = getattr(array, "shape", None)
        raise ValueError(f"{name}: shape {shape}, expected ({length},) of {np.dtype(dtype)}")
    return int(array.ctypes.data)


#: Settings the ``osqp`` binding still takes under their OSQP 0.6 names.
RENAMED_SETTINGS = {"polish": "polishing", "warm_start": "warm_starting"}
#: The names :class:`Engine` takes: the fields of ``OSQPSettings``.
SETTING_NAMES = frozenset(name for name, _ in _Settings._fields_)


class Engine:
    """One OSQP solver set up through the C API (module docstring).

    The arrays :attr:`x`, :attr:`info_words` and :attr:`info_reals` and the struct
    :attr:`info` are views of OSQP's own memory: valid until :meth:`close`, which sets them to
    None.

    Args:
        p: P's upper triangle ``(values, row indices, column pointers)`` (CSC), (n, n).
        q: Linear cost (n,).
        a: A ``(values, row indices, column pointers)`` (CSC), (m, n).
        lower: Lower bounds (m,).
        upper: Upper bounds (m,).
        settings: OSQP settings by name (:data:`SETTING_NAMES`; booleans as 0/1).

    Raises:
        ValueError: An unknown setting, an array OSQP cannot read as given, or column
            pointers and row indices that do not describe a CSC matrix of that shape.
        osqp.OSQPException: ``osqp_setup`` refused the problem (its exit code), as the binding
            raises it.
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
        self._keep = [np.ascontiguousarray(x, dtype=float) for x in (q, lower, upper)]
        matrices = []
        for (values, rows, pointers), shape in zip((p, a), ((n, n), (m, n)), strict=True):
            values = np.ascontiguousarray(values, dtype=float)
            rows = np.ascontiguousarray(rows, dtype=_INDEX)
            pointers = np.ascontiguousarray(pointers, dtype=_INDEX)
            nonzeros = values.shape[0]
            if not (
                pointers.shape == (shape[1] + 1,)
                and pointers[0] == 0
                and pointers[-1] == nonzeros
                and np.all(np.diff(pointers) >= 0)
                and rows.shape == (nonzeros,)
                and (nonzeros == 0 or (rows.min() >= 0 and rows.max() < shape[0]))
            ):
                raise ValueError(f"not a CSC matrix of shape {shape} with {nonzeros} entries")
            self._keep += [values, rows, pointers]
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
        options = default_settings(lib)
        for name, value in settings.items():
            name = RENAMED_SETTINGS.get(name, name)
            if name not in SETTING_NAMES:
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
            ctypes.addressof(options),
        )
        if code or not solver:
            if solver:
                lib.osqp_cleanup(ctypes.cast(solver, _VOID))
            raise osqp.OSQPException(code)
        self._solver = solver
        self.handle = ctypes.cast(solver, _VOID).value
        self.info: Any = solver.contents.info.contents  # reads OSQP's memory, no copy
        address = solver.contents.solution.contents.x
        self.x: Any = np.ctypeslib.as_array(ctypes.cast(address, ctypes.POINTER(_FLOAT)), (n,))
        #: ``(x, y)`` zeros for a cold start.
        self.zeros = (np.zeros(n), np.zeros(m))
        self._addresses: dict[str, tuple[np.ndarray, int]] = {}
        #: The solver's and the C functions' addresses and the sizes, for
        #: :func:`update_and_solve` (int64, indexed by :data:`HANDLE` ... :data:`ROWS`).
        self.calls = np.array(
            [
                self.handle,
                *(
                    ctypes.cast(getattr(lib, name), _VOID).value
                    for name in (
                        "osqp_update_data_mat",
                        "osqp_update_data_vec",
                        "osqp_warm_start",
                        "osqp_solve",
                    )
                ),
                self.p_entries,
                self.a_entries,
                n,
                m,
            ],
            dtype=np.int64,
        )
        # the info struct's words and reals as arrays over OSQP's memory, for compiled reads
        size = ctypes.sizeof(_Info)
        raw = memoryview((ctypes.c_char * size).from_address(ctypes.addressof(self.info)))
        word = ctypes.sizeof(_INT)
        self.info_words: Any = np.frombuffer(raw, dtype=np.int32 if word == 4 else np.int64)
        self.info_reals: Any = np.frombuffer(raw, dtype=np.float64, count=size // 8)
        #: Where :func:`~exo_vsa.allocation.kernel.solve` reads OSQP's info: a one-record
        #: :data:`INFO_LAYOUT` array of word and real indices, and the status values it tests.
        self.info_layout = np.zeros(1, dtype=INFO_LAYOUT)
        layout = self.info_layout[0]
        layout["status"] = _Info.status_val.offset // word
        layout["iterations"] = _Info.iter.offset // word
        layout["objective"] = _Info.obj_val.offset // 8
        layout["update_time"] = _Info.update_time.offset // 8
        layout["solve_time"] = _Info.solve_time.offset // 8
        layout["solved"] = int(ext_builtin.OSQP_SOLVED)

    def _cached(self, array: np.ndarray, length: int, name: str) -> int:
        """:func:`_address`, remembered for the last array passed as ``name`` (the allocator
        passes the same buffers every solve; the reference keeps the address valid)."""
        known = self._addresses.get(name)
        if known is not None and known[0] is array:
            return known[1]
        address = _address(array, length, float, name)
        self._addresses[name] = (array, address)
        return address

    def check_buffers(
        self, px: np.ndarray, q: np.ndarray, ax: np.ndarray, lower: np.ndarray, upper: np.ndarray
    ) -> None:
        """``ValueError`` unless OSQP may read these buffers as this problem's (lengths,
        dtype, layout): done once for buffers that compiled code then passes every solve
        (:func:`update_and_solve` checks their lengths again itself)."""
        n, m = self.variables, self.constraints
        self._cached(px, self.p_entries, "P_x")
        self._cached(ax, self.a_entries, "A_x")
        self._cached(q, n, "q")
        self._cached(lower, m, "l")
        self._cached(upper, m, "u")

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
        x, y = self.zeros
        return int(self._lib.osqp_warm_start(self.handle, x.ctypes.data, y.ctypes.data))

    def solve(self) -> int:
        """Run OSQP; its status is in :attr:`info`, its iterate in :attr:`x` (a view)."""
        return int(self._lib.osqp_solve(self.handle))

    def close(self) -> None:
        """Free OSQP's memory (idempotent); the views of it become None."""
        if self.handle is not None:
            self._lib.osqp_cleanup(self.handle)
            self.handle = None
            if getattr(self, "calls", None) is not None:
                self.calls[HANDLE] = 0
        self.x = self.info = self.info_words = self.info_reals = None

    def __del__(self) -> None:
        self.close()


__all__ = [
    "INFO_LAYOUT",
    "RENAMED_SETTINGS",
    "SETTING_NAMES",
    "SIZE_MISMATCH",
    "Engine",
    "compiled_calls",
    "default_settings",
    "library",
    "update_and_solve",
]
