r"""An independent dense assembly of the allocation QP, for cross-checks (numpy, no kernels).

Written from the formulas of :mod:`exo_vsa.allocation.problem`'s docstring and of the DSO-VSA
model (reference section 8), not from the package's code: the compliance box from the pivot
law's inverse, the envelope's tangent rows from :math:`\theta_{mech}/c` and
:math:`h_{s,max}\sqrt{k_s/c}`, the objective from ``J``, ``K_d`` and the weights. The test
compares it with what ``ImpedanceAllocator.build`` returns (the buffers OSQP solves).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from exo_vsa.actuator import DSOVSAParams
from exo_vsa.allocation import AllocatorSettings, ImpedanceTarget

TORQUE_PRIORITY = 1e4
SOFTNESS_KAPPA = 1e-4
PROXIMAL_FLOOR = 1e-3


@dataclass(frozen=True)
class ReferenceProblem:
    """Dense OSQP form ``1/2 x^T P x + q^T x + constant``, ``l <= A x <= u``."""

    P: np.ndarray
    q: np.ndarray
    A: np.ndarray
    l: np.ndarray
    u: np.ndarray
    constant: float
    compliance_bounds: np.ndarray
    torque_demand: np.ndarray
    w_soft: np.ndarray
    w_prox: np.ndarray


def compliance_of_pivot(params: DSOVSAParams, pivot: float) -> float:
    """Stiffness law ``k = r_tau^2 k_s (l / (l_t - l))^2`` inverted to compliance [rad/(N·m)]."""
    return 1.0 / (params.lever_gain * (pivot / (params.stroke - pivot)) ** 2)


def compliance_bounds(
    params: tuple[DSOVSAParams, ...], compliance: np.ndarray, settings: AllocatorSettings
) -> np.ndarray:
    """(n, 2) box: pivot range and rate limit around the previous compliance."""
    bounds = np.empty((len(params), 2))
    for i, (p, c) in enumerate(zip(params, compliance, strict=True)):
        pivot = p.stroke / (1.0 + np.sqrt(p.lever_gain * c))
        step = (settings.pivot_rate or p.stroke / p.stiffness_variation_time) * settings.period
        step = step if settings.rate_limit else np.inf
        low = max(pivot - step, settings.pivot_min)
        high = min(pivot + step, settings.pivot_max)
        if low > high:
            low = high = pivot + step if pivot < settings.pivot_min else pivot - step
        bounds[i] = compliance_of_pivot(p, high), compliance_of_pivot(p, low)
    return bounds


def symmetric_terms(
    weighted: np.ndarray, previous: np.ndarray, sqrt_stiffness: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float]:
    """Gauss-Newton terms of the stiffness-relative match ``||Pi - M^+||^2`` at ``previous``."""
    projector = sqrt_stiffness @ np.linalg.pinv(sqrt_stiffness)
    m0 = weighted @ np.diag(previous) @ weighted.T
    inverse = np.linalg.pinv(m0, rcond=1e-9, hermitian=True)
    z = inverse @ weighted
    target = 2.0 * inverse - projector
    linear = np.array([z[:, i] @ target @ z[:, i] for i in range(len(previous))])
    return (z.T @ z) ** 2, linear, float(np.sum(target**2))


def nominal_compliance(
    jacobian: np.ndarray,
    target: ImpedanceTarget,
    demand: np.ndarray,
    params: tuple[DSOVSAParams, ...],
    settings: AllocatorSettings,
) -> np.ndarray:
    """The nominal compliance of the log pull: the target's, or ``1 / clip(j_i^T K_d j_i,
    k_floor, k_max)`` with k_floor the lowest stiffness whose envelope min(delta theta_mech,
    h sqrt(k_s delta)) holds |demand| / shrink, clipped to the pivot range [rad/(N·m)]."""
    if target.nominal_stiffness is not None:
        return 1.0 / target.nominal_stiffness
    shrink = settings.envelope_use * (1.0 - settings.envelope_margin)
    out = np.empty(len(params))
    for i, p in enumerate(params):
        column = jacobian[:3, i]
        share = column @ target.cartesian_stiffness @ column
        torque = abs(demand[i]) / shrink
        floor = max(
            torque / p.max_deflection_mech,
            torque**2 / (p.spring_max_compression**2 * p.spring_constant),
        )
        value = max(share, floor)
        low = compliance_of_pivot(p, settings.pivot_max)
        high = compliance_of_pivot(p, settings.pivot_min)
        out[i] = high if value <= 0.0 else min(max(1.0 / value, low), high)
    return out


def swivel_terms(
    jacobian: np.ndarray, target: ImpedanceTarget, previous: np.ndarray
) -> tuple[np.ndarray, float, float]:
    """``(g, r, w)``: gradient of ln k_n in xc, residual ln(k_n / k_target) and weight of the
    swivel term, k_n = n^T diag(1/c) n along the null vector n of the translational Jacobian
    (``w = 0``: no term)."""
    n = len(previous)
    if target.swivel_stiffness is None or target.swivel_weight == 0.0 or n != 4 or target.rank < 3:
        return np.zeros(n), 0.0, 0.0
    _, sv, vt = np.linalg.svd(jacobian[:3])
    if not sv[-1] > 1e-6 * sv[0]:
        return np.zeros(n), 0.0, 0.0
    null = vt[-1]
    swivel = float(np.sum(null**2 / previous))
    gradient = -(null**2 / previous) / swivel  # d ln k_n / d xc at xc = 1
    return gradient, float(np.log(swivel / target.swivel_stiffness)), target.swivel_weight


def build_problem(
    jacobian: np.ndarray,
    target: ImpedanceTarget,
    previous: np.ndarray,
    params: tuple[DSOVSAParams, ...],
    settings: AllocatorSettings,
) -> ReferenceProblem:
    """The QP at Jacobian (6, n) for ``target``, linearised at compliance ``previous``."""
    n = jacobian.shape[1]
    theta = np.array([p.max_deflection_mech for p in params])
    spring = np.array([p.spring_max_compression * np.sqrt(p.spring_constant) for p in params])
    nominal = np.array([p.nominal_torque for p in params])
    demand = np.zeros(n) if target.joint_torque is None else target.joint_torque.copy()
    if target.wrench is not None:
        demand = demand + jacobian.T @ target.wrench
    root, scale = target.sqrt_stiffness, previous
    weighted = root @ jacobian[:3]
    gram = weighted.T @ weighted
    w_cart = target.cartesian_weight
    hessian = 2.0 * w_cart * gram**2 * np.outer(scale, scale)
    linear = -2.0 * w_cart * np.diag(gram) * scale
    share = scale * np.diag(gram)
    constant = w_cart * target.rank
    w_sym = settings.symmetric_weight
    if w_sym > 0.0:
        h2, b2, c2 = symmetric_terms(weighted, previous, root)
        hessian += 2.0 * w_sym * h2 * np.outer(scale, scale)
        linear -= 2.0 * w_sym * b2 * scale
        share = share + w_sym * scale * np.sqrt(np.diag(h2))
        constant += w_sym * c2
    # log pull toward the nominal stiffness and the swivel residual, both linearised in
    # xc = c / c_prev (ln c = ln c_prev + xc - 1): w (xc - 1 + d)^2 and w_s (r + g^T (xc - 1))^2
    offset = np.log(previous / nominal_compliance(jacobian, target, demand, params, settings))
    w_nom = target.nominal_weight
    hessian += np.diag(np.full(n, 2.0 * w_nom))
    linear += 2.0 * w_nom * (offset - 1.0)
    constant += w_nom * float(np.sum((offset - 1.0) ** 2))
    g, r, w_sw = swivel_terms(jacobian, target, previous)
    hessian += 2.0 * w_sw * np.outer(g, g)
    linear += 2.0 * w_sw * (r - g.sum()) * g
    constant += w_sw * (r - g.sum()) ** 2
    curvature = np.diag(hessian).copy()
    if target.joint_stiffness is not None:
        w_joint = np.broadcast_to(np.asarray(target.joint_stiffness_weight, float), (n,))
        gain = scale * target.joint_stiffness
        curvature += 2.0 * w_joint * gain**2
        linear -= 2.0 * w_joint * gain
        share = share + w_joint * gain
        constant += float(np.sum(w_joint))
    w_soft = settings.softness_weight / (1.0 + (share / SOFTNESS_KAPPA) ** 4)
    w_prox = settings.proximal_weight * (curvature + PROXIMAL_FLOOR)
    hessian[range(n), range(n)] = curvature + 2.0 * w_prox
    linear -= w_soft + 2.0 * w_prox
    w_tau = target.torque_weight * TORQUE_PRIORITY
    relative_demand = demand / nominal
    P = np.zeros((2 * n, 2 * n))
    P[:n, :n] = hessian
    P[range(n, 2 * n), range(n, 2 * n)] = 2.0 * w_tau
    q = np.concatenate([linear, -2.0 * w_tau * relative_demand])
    constant += float(np.sum(w_prox)) + float(w_tau * relative_demand @ relative_demand)

    bounds = compliance_bounds(params, previous, settings)
    shrink = settings.envelope_use * (1.0 - settings.envelope_margin)
    A = np.zeros((6 * n, 2 * n))
    lower = np.full(6 * n, -np.inf)
    upper = np.zeros(6 * n)
    A[range(2 * n), range(2 * n)] = 1.0
    lower[:n], upper[:n] = bounds[:, 0] / scale, bounds[:, 1] / scale
    lower[n : 2 * n], upper[n : 2 * n] = -shrink, shrink
    stop = shrink * theta / scale / nominal  # theta/c0 relative to nominal
    springs = shrink * spring / np.sqrt(scale) / nominal  # h sqrt(k_s/c0) relative
    for i in range(n):
        rows = 2 * n + 4 * i + np.arange(4)
        A[rows, i] = [stop[i], stop[i], 0.5 * springs[i], 0.5 * springs[i]]
        A[rows, n + i] = [1.0, -1.0, 1.0, -1.0]
        upper[rows] = [2.0 * stop[i], 2.0 * stop[i], 1.5 * springs[i], 1.5 * springs[i]]
    return ReferenceProblem(P, q, A, lower, upper, constant, bounds, demand, w_soft, w_prox)
