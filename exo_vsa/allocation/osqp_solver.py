"""OSQP behind one small adapter: a fixed sparsity set up once, fast updates, a result record.

:class:`OSQPSolver` owns one OSQP solver. By default it drives OSQP's C API directly
(:mod:`exo_vsa.allocation.osqp_capi`: the library the ``osqp`` wheel ships, through ctypes, and
from compiled code, :func:`exo_vsa.allocation.kernel.solve`); where that cannot be used (its
layout check fails, or settings only the binding knows) it goes through the binding's extension
object (``update_data_mat``, ``update_data_vec``, ``warm_start``, ``solve``), not the public
``OSQP.update`` / ``OSQP.solve`` wrappers, which add Python bookkeeping per call (42 us against
18 us for this 8-variable problem, ``bench/allocator.py``). Either way it is the same solver,
bit for bit. Nothing outside this module and ``osqp_capi`` touches OSQP's internals.

Solver failure is data (the way ``qpsolvers/solvers/osqp_.py`` reports it): :class:`Solution`
carries the status, and the next solve after a failure cold-starts from zero. An exception from
OSQP, or an exit code refusing the data, is reported as status ``"error: ..."``, never raised.
OSQP catches a Ctrl-C during its solve itself (status ``interrupted``); the adapter raises it
again as SIGINT, so that the program's own handling of Ctrl-C still happens.
"""

from __future__ import annotations

import signal
from dataclasses import dataclass
from typing import Any

import numpy as np
import osqp
import scipy.sparse as sparse

from exo_vsa.allocation.osqp_capi import (
    RENAMED_SETTINGS,
    SETTING_NAMES,
    SIZE_MISMATCH,
    Engine,
    compiled_calls,
    library,
)
from exo_vsa.exceptions import ParameterError

#: OSQP's status value of an accepted solution.
SOLVED = int(osqp.ext_builtin.OSQP_SOLVED)
#: OSQP's infinity (bounds beyond it are treated as absent). The extension object takes bounds
#: as given (the public wrapper clamps them), so buffers hold this value, not ``inf``.
INFINITY = float(osqp.constant("OSQP_INFTY"))
#: OSQP status names accepted as a solution.
ACCEPTED_STATUS = ("solved",)
#: OSQP's status value for a solve it stopped on SIGINT (Ctrl-C).
INTERRUPTED = int(osqp.ext_builtin.OSQP_SIGINT)
#: Settings only the binding converts (strings to OSQP's enums): with them the solver uses it.
BINDING_SETTINGS = frozenset({"solver_type", "cg_preconditioner"})


@dataclass(frozen=True)
class Solution:
    """One OSQP solve (after ``qpsolvers.Solution``).

    Attributes:
        status: OSQP's status name (``"solved"``, ``"maximum iterations reached"``, ...) or
            ``"error: <exception type or exit code>"`` (nothing was solved).
        found: The status is an accepted one (:data:`ACCEPTED_STATUS`).
        x: The primal solution (an array of its own), or None if nothing was solved.
        iterations: OSQP iterations.
        obj_val: OSQP's objective value ``1/2 x^T P x + q^T x`` [-].
        setup_time: OSQP's own set-up time [s] (0 unless this solve set OSQP up).
        update_time: OSQP's own time for the data update [s].
        solve_time: OSQP's own solve time [s].
    """

    status: str
    found: bool
    x: np.ndarray | None
    iterations: int
    obj_val: float
    setup_time: float = 0.0
    update_time: float = 0.0
    solve_time: float = 0.0


class OSQPSolver:
    """A QP ``min 1/2 x^T P x + q^T x s.t. l <= A x <= u`` with a fixed sparsity pattern.

    Args:
        p_pattern: ``(rows, columns)`` of P's upper-triangle entries, in CSC order.
        a_pattern: ``(rows, columns)`` of A's entries, in CSC order.
        shape: ``(variables, constraints)``.
        c_api: Call OSQP's C functions directly (default; :mod:`~exo_vsa.allocation.
            osqp_capi`, when its layout check passes) rather than through the binding.
        settings: OSQP settings (``eps_abs``, ``max_iter``, ...).

    Attributes:
        refreshes: Solves repeated on a fresh set-up after stopping at the iteration limit.
    """

    def __init__(
        self,
        p_pattern: tuple[np.ndarray, np.ndarray],
        a_pattern: tuple[np.ndarray, np.ndarray],
        shape: tuple[int, int],
        c_api: bool = True,
        **settings: Any,
    ) -> None:
        self._p_pattern, self._a_pattern = p_pattern, a_pattern
        self.variables, self.constraints = shape
        self.settings = dict(settings)
        names = {RENAMED_SETTINGS.get(name, name) for name in settings}
        unknown = names - SETTING_NAMES - BINDING_SETTINGS
        if unknown:
            raise ParameterError(
                "osqp settings", sorted(unknown), f"OSQP's settings: {sorted(SETTING_NAMES)}"
            )
        #: Whether this solver drives OSQP's C API (:mod:`exo_vsa.allocation.osqp_capi`)
        #: rather than the binding: asked for, its layout check passed, and no setting that
        #: only the binding converts.
        self.c_api = c_api and library() is not None and not names & BINDING_SETTINGS
        self._binding: osqp.OSQP | None = None  # the binding's OSQP object, if used
        self._engine: Any = None  # the binding's extension solver, or an osqp_capi.Engine
        self._checked: Any = None  # the engine compiled code was last cleared to drive
        self._compiled = compiled_calls()  # fixed for the process (the JIT, the library)
        self._zeros = (np.zeros(self.variables), np.zeros(self.constraints))
        self.cold = True
        self.refreshes = 0

    @property
    def ready(self) -> bool:
        """Whether OSQP has been set up (on the first :meth:`solve`)."""
        return self._engine is not None

    @property
    def compiles(self) -> bool:
        """Whether the solves may run compiled (:func:`exo_vsa.allocation.kernel.solve`): the
        C API with the JIT on (:func:`~exo_vsa.allocation.osqp_capi.compiled_calls`)."""
        return self.c_api and self._compiled

    def discard_warm_start(self) -> None:
        """Start the next solve from zero (after a failure or a reset)."""
        self.cold = True

    def solve(
        self, px: np.ndarray, q: np.ndarray, ax: np.ndarray, lower: np.ndarray, upper: np.ndarray
    ) -> Solution:
        """Solve with new values (P's and A's data in the fixed pattern's CSC order).

        Warm-starts from the previous solution unless the previous solve failed or
        :meth:`discard_warm_start` was called. Never raises.

        OSQP keeps the Ruiz scaling of its set-up data through later updates; when the data
        have moved far from it (a K_d = 0 target after stiff ones: curvatures of 1e-2 against
        torque weights of 1e4) it can stall at the iteration limit on a QP that a fresh set-up
        solves in a few hundred iterations. A solve that stops at the limit is therefore
        repeated once on a fresh set-up (new scaling) before it counts as a failure
        (``refreshes`` counts them; their set-up time is in ``setup_time``).
        """
        solution = self._solve_once(px, q, ax, lower, upper)
        if solution.status == "maximum iterations reached":
            solution = self.refresh(px, q, ax, lower, upper)
        return solution

    def refresh(
        self, px: np.ndarray, q: np.ndarray, ax: np.ndarray, lower: np.ndarray, upper: np.ndarray
    ) -> Solution:
        """The same data solved on a fresh set-up, cold (after a stop at the iteration
        limit: :meth:`solve`'s rule); counted in ``refreshes``."""
        self.refreshes += 1
        self._close()
        self.cold = True
        return self._solve_once(px, q, ax, lower, upper)

    def set_up(
        self, px: np.ndarray, q: np.ndarray, ax: np.ndarray, lower: np.ndarray, upper: np.ndarray
    ) -> tuple[float, Solution | None]:
        """Set OSQP up on this data without solving (the compiled path's first solve then
        solves it). Returns ``(OSQP's set-up time [s], None)``, or ``(0, failure)`` if OSQP
        refused it (never raises)."""
        try:
            return self._setup(px, q, ax, lower, upper), None
        except Exception as error:  # noqa: BLE001 - a failure is data, the loop goes on
            return 0.0, self._failure(f"error: {type(error).__name__}")

    def compiled_engine(self, vectors: tuple[np.ndarray, ...]) -> Any:
        """The C-API engine compiled code may drive directly (:func:`exo_vsa.allocation.
        kernel.solve`), once OSQP is set up and ``vectors`` (the caller's ``(px, q, ax, l, u)``
        buffers, the same objects every solve) have been checked against it; else None (not
        set up, the binding, or ``NUMBA_DISABLE_JIT``)."""
        engine = self._engine
        if engine is None or not self._compiled or not isinstance(engine, Engine):
            return None
        if self._checked is not engine:
            engine.check_buffers(*vectors)
            self._checked = engine
        return engine

    def solved(self, engine: Any, outcome: tuple[Any, ...]) -> Solution:
        """The :class:`Solution` of a compiled solve on ``engine`` from its
        :data:`~exo_vsa.allocation.records.SOLVE_RESULT` record as a tuple (``tolist()``),
        with the adapter's statuses (a Ctrl-C OSQP caught is raised again as SIGINT)."""
        code, stage, status, iterations, objective, update_time, solve_time = outcome[:7]
        if stage == 2 and status == INTERRUPTED:
            signal.raise_signal(signal.SIGINT)
        if code == SIZE_MISMATCH:
            return self._failure("error: ValueError")
        if code:
            return self._failure(f"error: OSQP exit code {code} on {_STAGES[stage]}")
        found = status == SOLVED
        self.cold = not found
        return Solution(
            engine.info.status.decode(),
            found,
            engine.x.copy(),
            iterations,
            objective,
            0.0,
            update_time,
            solve_time,
        )

    def _solve_once(
        self, px: np.ndarray, q: np.ndarray, ax: np.ndarray, lower: np.ndarray, upper: np.ndarray
    ) -> Solution:
        """One update-and-solve (set up first if needed); never raises (but for a Ctrl-C
        OSQP caught, raised again)."""
        setup_time = 0.0
        try:
            if self._engine is None:
                setup_time = self._setup(px, q, ax, lower, upper)
            engine = self._engine
            on_c = isinstance(engine, Engine)
            if on_c:
                code = engine.update_data_mat(px, ax) or engine.update_data_vec(q, lower, upper)
                if self.cold and not code:
                    code = engine.warm_start_zero()
            else:
                code = engine.update_data_mat(P_x=px, P_i=None, A_x=ax, A_i=None)
                code = code or engine.update_data_vec(q=q, l=lower, u=upper)
                if self.cold and not code:
                    code = engine.warm_start(*self._zeros)
            if code:  # OSQP refused the data (it prints why): nothing was solved
                return self._failure(f"error: OSQP exit code {code} on update")
            code = engine.solve()
            if int(engine.info.status_val) == INTERRUPTED:
                signal.raise_signal(signal.SIGINT)
            if on_c and code:
                return self._failure(f"error: OSQP exit code {code} on solve")
        except Exception as error:  # noqa: BLE001 - a failure is data, the loop goes on
            return self._failure(f"error: {type(error).__name__}")
        info = engine.info
        if on_c:
            status, x = info.status.decode(), engine.x.copy()  # x: a view of OSQP's memory
        else:
            status, x = str(info.status), engine.solution.x  # a new array on every access
        found = status in ACCEPTED_STATUS
        self.cold = not found
        return Solution(
            status,
            found,
            x,
            int(info.iter),
            float(info.obj_val),
            setup_time,
            float(info.update_time),
            float(info.solve_time),
        )

    def _failure(self, status: str) -> Solution:
        self.cold = True
        return Solution(status, False, None, 0, float("nan"))

    def _setup(
        self, px: np.ndarray, q: np.ndarray, ax: np.ndarray, lower: np.ndarray, upper: np.ndarray
    ) -> float:
        """Set OSQP up with the fixed pattern; returns OSQP's set-up time [s]. Raises what
        OSQP raises (the callers turn it into a failure)."""
        n, m = self.variables, self.constraints
        self._close()
        if self.c_api:  # bounds clamped to OSQP's infinity, as the binding's setup does
            lower = np.maximum(lower, -INFINITY)
            upper = np.minimum(upper, INFINITY)
            p = (px, *_csc_arrays(self._p_pattern, n))
            a = (ax, *_csc_arrays(self._a_pattern, n))
            self._engine = Engine(p, q, a, lower, upper, self.settings)
            return float(self._engine.info.setup_time)
        solver = osqp.OSQP()
        solver.setup(
            _csc(px, self._p_pattern, (n, n)),
            q,
            _csc(ax, self._a_pattern, (m, n)),
            lower,
            upper,
            **self.settings,
        )
        self._binding, self._engine = solver, solver._solver
        return float(self._engine.info.setup_time)

    def _close(self) -> None:
        """Forget the set-up solver, freeing a C-API engine's memory now (a binding's is
        freed with its object)."""
        if isinstance(self._engine, Engine):
            self._engine.close()
        self._binding = self._engine = self._checked = None


#: The adapter's names of the calls an exit code came from (by ``update_and_solve``'s stage).
_STAGES = ("update", "update", "solve")


def _csc_arrays(
    pattern: tuple[np.ndarray, np.ndarray], columns: int
) -> tuple[np.ndarray, np.ndarray]:
    """``(row indices, column pointers)`` of a CSC-ordered ``(rows, columns)`` pattern."""
    rows, cols = pattern
    return np.asarray(rows), np.searchsorted(cols, np.arange(columns + 1))


def _csc(
    values: np.ndarray, pattern: tuple[np.ndarray, np.ndarray], shape: tuple[int, int]
) -> sparse.csc_matrix:
    rows, indptr = _csc_arrays(pattern, shape[1])
    return sparse.csc_matrix((values, rows, indptr), shape=shape)


__all__ = [
    "ACCEPTED_STATUS",
    "INFINITY",
    "INTERRUPTED",
    "OSQPSolver",
    "SOLVED",
    "Solution",
]
