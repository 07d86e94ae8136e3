r"""Building the allocation QP (pure functions): matrices a test can inspect.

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

#: Rows per joint: compliance box, torque box, then 4 tangent rows.
ROWS_PER_JOINT = 6
#: Internal multiplier of the torque weight: a torque miss of 1 % of nominal costs as much as a
#: full miss on one Cartesian direction, so the stiffness yields first when they conflict.
TORQUE_PRIORITY = 1e4
#: Share of constrained compliance below which a joint counts as free for the softness push.
SOFTNESS_KAPPA = 1e-4
#: Curvature floor of the proximal term (relative compliance) [-].
PROXIMAL_FLOOR = 1e-3


@dataclass(frozen=True)
class AllocationProblem:
    """One tick's QP in OSQP form, dense (the solver keeps its own fixed sparse pattern).

    Attributes:
        P: Hessian (2n, 2n), symmetric [-].
        q: Linear term (2n,) [-].
        A: Constraint matrix (6n, 2n) [-].
        l: Lower bounds (6n,) [-].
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


def sparsity(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Fixed structural pattern ``(P_upper, A)`` as boolean arrays for ``n`` joints."""
    pattern_p = np.zeros((2 * n, 2 * n), dtype=bool)
    pattern_p[:n, :n] = np.triu(np.ones((n, n), dtype=bool))
    pattern_p[range(n, 2 * n), range(n, 2 * n)] = True
    pattern_a = np.zeros((ROWS_PER_JOINT * n, 2 * n), dtype=bool)
    pattern_a[range(2 * n), range(2 * n)] = True
    for i in range(n):
        rows = 2 * n + 4 * i + np.arange(4)
        pattern_a[rows, i] = True
        pattern_a[rows, n + i] = True
    return pattern_p, pattern_a


def cartesian_terms(jacobian_linear: np.ndarray, sqrt_stiffness: np.ndarray) -> tuple:
    r"""``(H, b)`` of the weighted Cartesian match for compliances ``c`` [rad/(N·m)].

    Args:
        jacobian_linear: Linear frame Jacobian (3, n) [m/rad], world-aligned.
        sqrt_stiffness: :math:`K_d^{1/2}` (3, 3) [N^0.5/m^0.5].
    """
    weighted = sqrt_stiffness @ jacobian_linear
    gram = weighted.T @ weighted
    return gram * gram, np.diag(gram).copy()


def regularisation_weights(
    share: np.ndarray, curvature: np.ndarray, w_soft: float, w_prox: float
) -> tuple[np.ndarray, np.ndarray]:
    """Per-joint softness and proximal weights (see the module docstring).

    Args:
        share: Each joint's share of the constrained compliance r_i [-].
        curvature: Diagonal curvature h_ii of the match terms in relative compliance [-].
        w_soft: Softness weight w_s [-].
        w_prox: Proximal weight w_p [-].
    """
    return (
        w_soft / (1.0 + (share / SOFTNESS_KAPPA) ** 4),
        w_prox * (curvature + PROXIMAL_FLOOR),
    )


def stiffness_relative_terms(
    weighted: np.ndarray, previous: np.ndarray, projector: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float]:
    """``(H2, b2, constant)`` of the linearised stiffness-relative error (module docstring).

    Args:
        weighted: :math:`K_d^{1/2} J` (3, n).
        previous: Previous compliances c_prev (n,) [rad/(N·m)] (the linearisation point).
        projector: Projector onto the range of K_d (3, 3).
    """
    m0 = (weighted * previous) @ weighted.T
    eigenvalues, vectors = np.linalg.eigh(m0)
    keep = eigenvalues > 1e-9 * max(float(eigenvalues.max()), 1e-300)
    inverse = (vectors[:, keep] / eigenvalues[keep]) @ vectors[:, keep].T
    z = inverse @ weighted
    gram = z.T @ z
    target = 2.0 * inverse - projector
    linear = np.einsum("ki,kl,li->i", z, target, z)
    return gram * gram, linear, float(np.sum(target * target))


def projector_of(sqrt_stiffness: np.ndarray) -> np.ndarray:
    """Projector onto the range of K_d from K_d^(1/2) (3, 3)."""
    return sqrt_stiffness @ np.linalg.pinv(sqrt_stiffness)


def build_problem(
    jacobian: np.ndarray,
    sqrt_stiffness: np.ndarray,
    rank: int,
    torque_demand: np.ndarray,
    joint_stiffness: np.ndarray | None,
    weights: tuple[float, np.ndarray, float, float, float],
    compliance_bounds: np.ndarray,
    previous_compliance: np.ndarray,
    constants: tuple[np.ndarray, ...],
    envelope_use: float,
    margin: float,
    symmetric_weight: float = 0.0,
) -> AllocationProblem:
    """Assemble one tick's QP from its ingredients (pure).

    Args:
        jacobian: Frame Jacobian (6, n) of the actuated joints [m/rad; rad/rad], world-aligned.
        sqrt_stiffness: K_d^(1/2) (3, 3) [N^0.5/m^0.5].
        rank: Rank of K_d (the objective's constant).
        torque_demand: Desired joint torque (n,) [N·m].
        joint_stiffness: Per-joint stiffness targets (n,) [N·m/rad] or None.
        weights: ``(cartesian, joint_stiffness (n,), torque, softness, proximal)`` [-].
        compliance_bounds: (n, 2) allowed compliance box [rad/(N·m)].
        previous_compliance: c_prev (n,) > 0: scale and linearisation point [rad/(N·m)].
        constants: ``(theta_mech, h*sqrt(k_s), tau_nominal)`` per joint, see ``envelope``.
        envelope_use: Fraction of the torque envelope a command may use [-] (headroom for the
            impedance's own deflection and disturbances).
        margin: Relative shrink of the envelope rows absorbing OSQP's tolerance [-].
        symmetric_weight: w_S of the stiffness-relative match [-] (0: the reference's form).
    """
    n = jacobian.shape[1]
    w_cart, w_joint, w_torque, w_soft, w_prox = weights
    theta, spring, nominal = constants
    scale = previous_compliance
    hessian, linear = cartesian_terms(jacobian[:3], sqrt_stiffness)

    P = np.zeros((2 * n, 2 * n))
    q = np.zeros(2 * n)
    P[:n, :n] = 2.0 * w_cart * hessian * np.outer(scale, scale)
    q[:n] = -2.0 * w_cart * linear * scale
    share = scale * linear  # c_prev |u_i|^2
    constant = w_cart * rank
    if symmetric_weight > 0.0:
        weighted = sqrt_stiffness @ jacobian[:3]
        h2, b2, c2 = stiffness_relative_terms(
            weighted, previous_compliance, projector_of(sqrt_stiffness)
        )
        P[:n, :n] += 2.0 * symmetric_weight * h2 * np.outer(scale, scale)
        q[:n] -= 2.0 * symmetric_weight * b2 * scale
        constant += symmetric_weight * c2
        # the joint's share of the stiffness-relative term counts for the softness push too
        share = share + symmetric_weight * scale * np.sqrt(np.diag(h2))
    curvature = P[range(n), range(n)].copy()
    if joint_stiffness is not None:
        gain = scale * joint_stiffness
        curvature += 2.0 * w_joint * gain**2
        q[:n] -= 2.0 * w_joint * gain
        share = share + w_joint * gain
        constant += float(np.sum(w_joint))
    w_soft_i, w_prox_i = regularisation_weights(share, curvature, w_soft, w_prox)
    P[range(n), range(n)] = curvature + 2.0 * w_prox_i
    q[:n] -= w_soft_i + 2.0 * w_prox_i
    constant += float(np.sum(w_prox_i))
    demand = torque_demand / nominal
    w_tau = w_torque * TORQUE_PRIORITY
    P[range(n, 2 * n), range(n, 2 * n)] = 2.0 * w_tau
    q[n:] = -2.0 * w_tau * demand
    constant += float(w_tau * demand @ demand)

    A = np.zeros((ROWS_PER_JOINT * n, 2 * n))
    lower = np.full(ROWS_PER_JOINT * n, -np.inf)
    upper = np.zeros(ROWS_PER_JOINT * n)
    A[range(n), range(n)] = 1.0
    lower[:n] = compliance_bounds[:, 0] / scale
    upper[:n] = compliance_bounds[:, 1] / scale
    A[range(n, 2 * n), range(n, 2 * n)] = 1.0
    shrink = envelope_use * (1.0 - margin)
    lower[n : 2 * n] = -shrink  # nominal torque, with the same headroom as the spring rows
    upper[n : 2 * n] = shrink
    piece_1 = shrink * theta / (scale * nominal)  # theta/c0, relative to nominal
    piece_2 = shrink * spring / (np.sqrt(scale) * nominal)  # h sqrt(k/c0), relative
    joints = np.arange(n)
    base = 2 * n + 4 * joints
    for offset, slope, intercept, sign in (
        (0, piece_1, 2.0 * piece_1, 1.0),
        (1, piece_1, 2.0 * piece_1, -1.0),
        (2, 0.5 * piece_2, 1.5 * piece_2, 1.0),
        (3, 0.5 * piece_2, 1.5 * piece_2, -1.0),
    ):
        A[base + offset, joints] = slope
        A[base + offset, n + joints] = sign
        upper[base + offset] = intercept
    return AllocationProblem(
        P=P,
        q=q,
        A=A,
        l=lower,
        u=upper,
        compliance_scale=scale,
        torque_scale=nominal,
        torque_demand=torque_demand,
        compliance_bounds=compliance_bounds,
        constant=constant,
        regularisation=(w_soft_i, w_prox_i),
    )
