"""OSQP behind one small adapter: a fixed sparsity set up once, fast updates, a result record.

:class:`OSQPSolver` owns the OSQP object. Each :meth:`~OSQPSolver.solve` writes the new values of
P, A, q, l and u through OSQP's extension object (``update_data_mat``, ``update_data_vec``,
``warm_start``, ``solve``): the public ``OSQP.update`` / ``OSQP.solve`` wrappers add Python
bookkeeping per call (measured 42 us against 18 us for this 8-variable problem,
``bench/allocator.py``). Nothing outside this module touches OSQP's private attributes.

Solver failure is data (the way ``qpsolvers/solvers/osqp_.py`` reports it): :class:`Solution`
carries the status, and the next solve after a failure cold-starts from zero. An exception from
OSQP, or an exit code refusing the data, is reported as status ``"error: ..."``, never raised.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import osqp
import scipy.sparse as sparse

from exo_vsa.allocation.osqp_capi import Engine, compiled_calls, library

#: OSQP's status value of an accepted solution.
SOLVED = int(osqp.ext_builtin.OSQP_SOLVED)
#: OSQP's infinity (bounds beyond it are treated as absent). The extension object takes bounds
#: as given (the public wrapper clamps them), so buffers hold this value, not ``inf``.
INFINITY = float(osqp.constant("OSQP_INFTY"))
#: OSQP status names accepted as a solution.
ACCEPTED_STATUS = ("solved",)
#: OSQP's status value for a solve stopped at the iteration limit (refreshed once).
MAX_ITER_REACHED = int(osqp.ext_builtin.OSQP_MAX_ITER_REACHED)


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
        self._osqp: Any = None
        self._engine: Any = None
        #: Solve through OSQP's C API (:mod:`exo_vsa.allocation.osqp_capi`) where it checks
        #: out, else through the ``osqp`` binding; the same solver and results either way.
        self.c_api = c_api and library() is not None
        self._c_api = False
        self._compiled = compiled_calls()
        self._checked: Any = None
        self._zeros = (np.zeros(self.variables), np.zeros(self.constraints))
        self.cold = True
        self.refreshes = 0

    @property
    def ready(self) -> bool:
        """Whether OSQP has been set up (on the first :meth:`solve`)."""
        return self._osqp is not None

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

    def compiled_engine(self, vectors: tuple[np.ndarray, ...]) -> Any:
        """The C-API engine compiled code may drive directly (:func:`exo_vsa.allocation.
        kernel.solve`), once OSQP is set up and ``vectors`` (the caller's ``(px, q, ax, l, u)``
        buffers, the same objects every solve) have been checked against it; else None (the
        first solve, the binding, or ``NUMBA_DISABLE_JIT``)."""
        engine = self._engine
        if not (self._c_api and self._compiled):
            return None
        if self._checked is not engine:
            engine.check_buffers(*vectors)
            self._checked = engine
        return engine

    def solved(self, engine: Any, status_value: int, result: np.ndarray) -> Solution:
        """The :class:`Solution` of a compiled solve on ``engine`` (``result``: the kernel's
        exit code, status value, iterations, objective, update and solve times)."""
        found = status_value == SOLVED
        self.cold = not found
        return Solution(
            engine.info.status.decode(),
            found,
            engine.x.copy(),
            int(result[2]),
            float(result[3]),
            0.0,
            float(result[4]),
            float(result[5]),
        )

    def failed(self, status: str) -> Solution:
        """A failed solve as data (``status``); the next one cold-starts."""
        return self._failure(status)

    def _solve_once(
        self, px: np.ndarray, q: np.ndarray, ax: np.ndarray, lower: np.ndarray, upper: np.ndarray
    ) -> Solution:
        """One update-and-solve (set up first if needed); never raises."""
        setup_time = 0.0
        try:
            if self._osqp is None:
                setup_time = self._setup(px, q, ax, lower, upper)
            engine = self._engine
            if self._c_api:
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
            if self._c_api and code:
                return self._failure(f"error: OSQP exit code {code} on solve")
        except Exception as error:  # noqa: BLE001 - a failure is data, the loop goes on
            return self._failure(f"error: {type(error).__name__}")
        info = engine.info
        if self._c_api:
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
        """Set OSQP up with the fixed pattern; returns OSQP's set-up time [s]."""
        n, m = self.variables, self.constraints
        self._close()
        if self.c_api:
            p = (px, *_csc_arrays(self._p_pattern, n))
            a = (ax, *_csc_arrays(self._a_pattern, n))
            self._engine = Engine(p, q, a, lower, upper, self.settings)
            self._osqp, self._c_api = self._engine, True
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
        self._osqp, self._engine, self._c_api = solver, solver._solver, False
        return float(self._engine.info.setup_time)

    def _close(self) -> None:
        """Free a C-API engine's memory now (a binding's is freed with its object)."""
        if self._c_api and self._engine is not None:
            self._engine.close()
        self._osqp = self._engine = None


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


__all__ = ["ACCEPTED_STATUS", "INFINITY", "MAX_ITER_REACHED", "OSQPSolver", "SOLVED", "Solution"]
