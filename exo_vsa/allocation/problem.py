r"""The allocation QP: its variables, objective and constraints, and its fixed sparsity.

One function assembles what OSQP solves (:func:`exo_vsa.allocation.kernel.fill`, compiled);
:meth:`ImpedanceAllocator.build <exo_vsa.allocation.ImpedanceAllocator.build>` returns the same
buffers as a dense :class:`AllocationProblem` (:func:`dense_problem`) so a test can inspect them
and compare them with an independent assembly (``tests/allocation_reference.py``).

Decision variables, scaled so that OSQP sees numbers of order one:
``x = (xc_1..xc_n, y_1..y_n)`` with joint compliance ``c_i = c_prev,i * xc_i`` [rad/(N·m)]
(relative to the previous command ``c_prev``, so ``xc = 1`` is "no change") and joint torque
``tau_i = tau_nom,i * y_i`` [N·m] (relative to the nominal torque).

Objective (OSQP form ``1/2 x^T P x + q^T x``), each term dimensionless:

- Cartesian match (reference section 8): :math:`w_K \|K_d^{1/2} (J\,\mathrm{diag}(c)\,J^T)
  K_d^{1/2} - \Pi\|_F^2` with :math:`\Pi` the projector onto the range of K_d. With
  :math:`u_i = K_d^{1/2} J_i` it is :math:`c^T H c - 2 b^T c + \mathrm{rank}` with
  :math:`H_{ij} = (u_i^T u_j)^2`, :math:`b_i = \|u_i\|^2`. Scale-free: every constrained
  direction counts relative to its target; free directions (zero eigenvalues) are unconstrained.
- Optional stiffness-relative match (``symmetric_weight`` w_S > 0, not in the reference): the
  compliance-relative error above bounds the cost of a too-stiff direction by 1, so targets the
  joints cannot reach come out too stiff in some direction. With w_S the objective also holds
  :math:`w_S \|\Pi - M^{+}\|_F^2`, :math:`M = K_d^{1/2} C K_d^{1/2}` (the stiffness-relative
  error), linearised each solve at ``M0`` (the previous command, Gauss-Newton):
  :math:`M^{+} \approx 2A - A M A`, :math:`A = M_0^{+}`, which is linear in c. Together the two
  errors are symmetric in stiffness and compliance. An achievable target is still a fixed point
  with zero cost.
- Joint stiffness targets: :math:`w_j (c_i k_{t,i} - 1)^2` (relative error).
- Torque: :math:`w_\tau W_\tau ((\tau_i - \tau_{d,i}) / \tau_{nom,i})^2` with
  ``W_tau = TORQUE_PRIORITY``: delivering the torque (gravity compensation, assistance) comes
  first; the difference is the slack where a demand is infeasible.
- Softness: :math:`-w_{s,i}\, xc_i`, a push toward compliance relative to the current command,
  on *free* joints only: :math:`w_{s,i} = w_s / (1 + (r_i/\kappa)^4)` with :math:`r_i` the
  joint's share of the constrained compliance (``c_prev |u_i|^2`` plus its joint-target term)
  and ``kappa = SOFTNESS_KAPPA``: it vanishes (to 1e-8 of w_s) once a joint carries 1 % of it.
  A joint no task constrains (e.g. every joint when K_d = 0) drifts toward the softest stiffness
  that still holds its torque; a constrained joint is not biased.
- Proximal (Levenberg-Marquardt style): :math:`w_{p,i} (xc_i - 1)^2` with
  :math:`w_{p,i} = w_p (h_{ii} + \delta)`, ``h_ii`` the diagonal curvature of the other terms and
  ``delta = PROXIMAL_FLOOR``. It keeps the QP well conditioned where the other terms leave a flat
  valley (rank-deficient K_d) and smooths the command in time; repeated solves at a fixed target
  converge to a minimiser of the other terms (proximal-point iteration).

The reported objective is the Cartesian, joint and torque terms only (no softness or proximal
term), so it can be compared with an independent solver.

Constraints (rows of A): compliance box (stiffness range and pivot-rate limit), torque box
(nominal torque), and the four tangent rows per joint of :mod:`exo_vsa.allocation.envelope`,
linearised at ``c_prev``: with ``c = c_prev xc`` they read ``|tau| <= theta/c_prev (2 - xc)``
and ``|tau| <= h sqrt(k_s/c_prev) (3 - xc)/2``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Rows per joint: compliance box, torque box, then the tangent rows.
ROWS_PER_JOINT = 6
#: Tangent rows of the envelope per joint: two pieces (deflection stop, spring), each for
#: +tau and -tau.
TANGENT_ROWS = 4
#: Internal multiplier of the torque weight: a torque miss of 1 % of nominal costs as much as a
#: full miss on one Cartesian direction, so the stiffness yields first when they conflict.
TORQUE_PRIORITY = 1e4
#: Share of constrained compliance below which a joint counts as free for the softness push.
SOFTNESS_KAPPA = 1e-4
#: Curvature floor of the proximal term (relative compliance) [-].
PROXIMAL_FLOOR = 1e-3
#: Largest multiplier of a joint's proximal weight (1e-2 x 100 = 1: half steps).
PROXIMAL_GAIN_MAX = 100.0


@dataclass(frozen=True)
class AllocationProblem:
    """One tick's QP in OSQP form, dense (the solver keeps its own fixed sparse pattern).

    Attributes:
        P: Hessian (2n, 2n), symmetric [-].
        q: Linear term (2n,) [-].
        A: Constraint matrix (6n, 2n) [-].
        l: Lower bounds (6n,) [-] (``-inf``: no bound).
        u: Upper bounds (6n,) [-].
        compliance_scale: c = compliance_scale * x[:n] [rad/(N·m)] (the previous command).
        torque_scale: tau = torque_scale * x[n:] [N·m].
        torque_demand: The torque asked for, ``joint_torque + J^T wrench`` [N·m].
        compliance_bounds: (n, 2) box on c from stiffness range and rate limit [rad/(N·m)].
        constant: Constant of the full objective [-] (``objective`` removes the left-out terms).
        regularisation: Per-joint ``(w_soft (n,), w_prox (n,))`` of the terms the reported
            objective leaves out.
    """

    P: np.ndarray
    q: np.ndarray
    A: np.ndarray
    l: np.ndarray
    u: np.ndarray
    compliance_scale: np.ndarray
    torque_scale: np.ndarray
    torque_demand: np.ndarray
    compliance_bounds: np.ndarray
    constant: float
    regularisation: tuple[np.ndarray, np.ndarray]

    def objective(self, x: np.ndarray) -> float:
        """Reported objective at scaled variables ``x`` [-] (no softness or proximal term)."""
        n = len(self.compliance_scale)
        w_soft, w_prox = self.regularisation
        left_out = -float(w_soft @ x[:n]) + float(w_prox @ (x[:n] - 1.0) ** 2)
        return float(0.5 * x @ self.P @ x + self.q @ x + self.constant) - left_out


def tangent_row(n: int, joint: int, piece: int, side: int) -> int:
    """Row of A of a tangent row: ``piece`` 0 (deflection stop) or 1 (spring), ``side`` 0
    (+tau) or 1 (-tau); the rows of joint ``joint`` follow the 2n box rows."""
    return 2 * n + TANGENT_ROWS * joint + 2 * piece + side


def sparsity(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Fixed structural pattern ``(P_upper, A)`` as boolean arrays for ``n`` joints."""
    pattern_p = np.zeros((2 * n, 2 * n), dtype=bool)
    pattern_p[:n, :n] = np.triu(np.ones((n, n), dtype=bool))
    pattern_p[range(n, 2 * n), range(n, 2 * n)] = True
    pattern_a = np.zeros((ROWS_PER_JOINT * n, 2 * n), dtype=bool)
    pattern_a[range(2 * n), range(2 * n)] = True
    for i in range(n):
        rows = tangent_row(n, i, 0, 0) + np.arange(TANGENT_ROWS)
        pattern_a[rows, i] = True
        pattern_a[rows, n + i] = True
    return pattern_p, pattern_a


@dataclass(frozen=True)
class Layout:
    """Where each entry of P (upper triangle) and A sits in OSQP's CSC data (column-major).

    Attributes:
        n: Joint count.
        p_rows, p_columns: Row and column of each entry of P's data.
        a_rows, a_columns: Row and column of each entry of A's data.
    """

    n: int
    p_rows: np.ndarray
    p_columns: np.ndarray
    a_rows: np.ndarray
    a_columns: np.ndarray

    def p_position(self, row: int, column: int) -> int:
        """Position of P's entry (row, column) (upper triangle) in P's data."""
        return int(np.flatnonzero((self.p_rows == row) & (self.p_columns == column))[0])

    def a_position(self, row: int, column: int) -> int:
        """Position of A's entry (row, column) in A's data."""
        return int(np.flatnonzero((self.a_rows == row) & (self.a_columns == column))[0])

    def a_values(self) -> np.ndarray:
        """A's data before the slopes are written: 1, and -1 on the torque of the -tau rows."""
        n = self.n
        tangent = self.a_rows >= 2 * n
        negative = tangent & (self.a_columns >= n) & ((self.a_rows - 2 * n) % 2 == 1)
        return np.where(negative, -1.0, 1.0)


def layout(n: int) -> Layout:
    """The CSC :class:`Layout` of :func:`sparsity` for ``n`` joints."""
    pattern_p, pattern_a = sparsity(n)
    p_columns, p_rows = np.nonzero(pattern_p.T)
    a_columns, a_rows = np.nonzero(pattern_a.T)
    return Layout(n, p_rows, p_columns, a_rows, a_columns)


def dense_problem(
    lay: Layout,
    qp: np.void,
    joints: np.ndarray,
    torque_scale: np.ndarray,
    constant: float,
    infinity: float,
) -> AllocationProblem:
    """The dense :class:`AllocationProblem` of the buffers OSQP is given (read, not re-built).

    Args:
        lay: The problem's sparsity layout.
        qp: A :func:`~exo_vsa.allocation.records.qp_dtype` record after ``kernel.fill``.
        joints: The :data:`~exo_vsa.allocation.records.JOINT` records of the same solve.
        torque_scale: Nominal torque per joint [N·m].
        constant: The objective's constant [-].
        infinity: The solver's infinity: a lower bound at or below ``-infinity`` is absent.
    """
    n = lay.n
    upper = np.zeros((2 * n, 2 * n))
    upper[lay.p_rows, lay.p_columns] = qp["px"]
    A = np.zeros((ROWS_PER_JOINT * n, 2 * n))
    A[lay.a_rows, lay.a_columns] = qp["ax"]
    lower = np.array(qp["l"], dtype=float)
    lower[lower <= -infinity] = -np.inf
    return AllocationProblem(
        P=upper + np.triu(upper, 1).T,
        q=np.array(qp["q"], dtype=float),
        A=A,
        l=lower,
        u=np.array(qp["u"], dtype=float),
        compliance_scale=np.array(joints["scale"], dtype=float),
        torque_scale=np.array(torque_scale, dtype=float),
        torque_demand=np.array(joints["demand"], dtype=float),
        compliance_bounds=np.stack([joints["compliance_low"], joints["compliance_high"]], axis=1),
        constant=float(constant),
        regularisation=(np.array(joints["w_soft"]), np.array(joints["w_prox"])),
    )
