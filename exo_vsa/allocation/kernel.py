"""The allocator's compiled per-solve arithmetic: the QP's values and the solution's record.

:meth:`ImpedanceAllocator.solve <exo_vsa.allocation.ImpedanceAllocator.solve>` keeps the small
matrix products in numpy and hands the per-joint arithmetic to these two functions (numba, no
fast-math, the same operations in the same order as the reference assembly
:func:`exo_vsa.allocation.problem.build_problem`, which a test compares them with):

- :func:`fill` writes this solve's values into the OSQP buffers;
- :func:`record` turns OSQP's solution (or the safe command) into the per-joint command and
  its flags, checked against the true envelope.

Per-joint constants ``joints`` (n, ``JOINT_CONSTANTS``), SI units: ``K_*`` columns.
"""

from __future__ import annotations

import math

from exo_vsa._numba import njit
from exo_vsa.allocation.problem import PROXIMAL_FLOOR, SOFTNESS_KAPPA

K_STROKE = 0  # l_t [m]
K_GAIN = 1  # lever gain of the stiffness law k = gain (l / (l_t - l))^2 [N·m/rad]
K_PIVOT_STEP = 2  # pivot travel per solve [m] (inf: no rate limit)
K_COMPLIANCE_MIN = 3  # [rad/(N·m)]
K_COMPLIANCE_MAX = 4
K_THETA = 5  # envelope constants (true_envelope): theta / c, spring / sqrt(c), nominal [N·m]
K_SPRING = 6
K_NOMINAL = 7
JOINT_CONSTANTS = 8

#: A torque differing from its demand by more than this fraction of the nominal torque (plus
#: 1e-3 of the demand) is reported as "cut" (about 0.056 N·m for the prototype).
TORQUE_CUT_TOLERANCE = 1e-3


@njit(cache=True)
def fill(  # noqa: ANN201
    sqrt_stiffness,  # noqa: ANN001
    jacobian,  # noqa: ANN001
    gram,  # noqa: ANN001
    scale,  # noqa: ANN001
    w_cart: float,
    pairs,  # noqa: ANN001
    diagonal,  # noqa: ANN001
    joint_weight,  # noqa: ANN001
    joint_stiffness,  # noqa: ANN001
    has_joint_target: bool,
    h2,  # noqa: ANN001
    b2,  # noqa: ANN001
    w_sym: float,
    w_soft_max: float,
    w_prox_scale: float,
    demand,  # noqa: ANN001
    q_torque,  # noqa: ANN001
    joints,  # noqa: ANN001
    shrink: float,
    pivot_min: float,
    pivot_max: float,
    slope_at,  # noqa: ANN001
    px,  # noqa: ANN001
    q,  # noqa: ANN001
    ax,  # noqa: ANN001
    lower,  # noqa: ANN001
    upper,  # noqa: ANN001
    bounds,  # noqa: ANN001
    w_soft,  # noqa: ANN001
    w_prox,  # noqa: ANN001
    share,  # noqa: ANN001
    curvature,  # noqa: ANN001
    linear,  # noqa: ANN001
) -> None:
    """This solve's QP values (``problem`` module: relative compliance ``x_c = c / c_prev``).

    Args:
        sqrt_stiffness: ``K_d^1/2`` (3, 3) [N^0.5/m^0.5].
        jacobian: The frame Jacobian (6, n) [m/rad, -] (its linear rows are used).
        gram: (n, n) written: ``(K^1/2 J)^T (K^1/2 J)`` [N·m/rad] (explicit sums: the result
            does not depend on a BLAS kernel's memory alignment).
        scale: The previous compliance c_prev (n,) [rad/(N·m)].
        w_cart: Cartesian weight [-].
        pairs: (p, 2) row, column of the compliance block's entries in CSC order.
        diagonal: (n,) position of each diagonal entry among ``pairs``.
        joint_weight, joint_stiffness: Joint-stiffness target weights [-] and stiffness
            [N·m/rad] (n,), used if ``has_joint_target``.
        h2, b2, w_sym: Stiffness-relative terms (n, n), (n,) and their weight (0: off).
        w_soft_max, w_prox_scale: Softness and proximal weights [-].
        demand: Torque demand (n,) [N·m].
        q_torque: ``-2 w_tau / nominal`` (n,) [1/(N·m)].
        joints: Per-joint constants (``K_*``).
        shrink: ``envelope_use (1 - envelope_margin)`` [-].
        pivot_min, pivot_max: Pivot range [m].
        slope_at: (n, 4) positions of each joint's tangent slopes in ``ax``.
        px, q, ax, lower, upper: OSQP buffers, written (the torque box rows untouched).
        bounds: (n, 2) compliance box, written [rad/(N·m)].
        w_soft, w_prox: (n,) the regularisation weights used, written [-].
        share, curvature, linear: (n,) scratch.
    """
    n = scale.shape[0]
    for r in range(n):
        for c in range(r, n):
            total = 0.0
            for k in range(3):
                left = 0.0
                right = 0.0
                for m in range(3):
                    left += sqrt_stiffness[k, m] * jacobian[m, r]
                    right += sqrt_stiffness[k, m] * jacobian[m, c]
                total += left * right
            gram[r, c] = total
            gram[c, r] = total
    w_cart2 = 2.0 * w_cart
    for position in range(pairs.shape[0]):
        r, c = pairs[position, 0], pairs[position, 1]
        value = w_cart2 * gram[r, c] * gram[r, c] * scale[r] * scale[c]
        if w_sym > 0.0:
            value += 2.0 * w_sym * h2[r, c] * scale[r] * scale[c]
        px[position] = value
    minus = -2.0 * w_cart
    for i in range(n):
        x = scale[i] * gram[i, i]
        share[i] = x
        curvature[i] = w_cart2 * x * x
        linear[i] = minus * x
    if w_sym > 0.0:
        for i in range(n):
            curvature[i] += 2.0 * w_sym * h2[i, i] * scale[i] * scale[i]
            linear[i] -= 2.0 * w_sym * b2[i] * scale[i]
            share[i] += w_sym * scale[i] * math.sqrt(h2[i, i])
    if has_joint_target:
        for i in range(n):
            gain = scale[i] * joint_stiffness[i]
            w2 = 2.0 * joint_weight[i]
            curvature[i] += w2 * gain * gain
            linear[i] -= w2 * gain
            share[i] += joint_weight[i] * gain
    for i in range(n):
        w_soft[i] = w_soft_max / (1.0 + (share[i] / SOFTNESS_KAPPA) ** 4.0)
        w_prox[i] = w_prox_scale * (curvature[i] + PROXIMAL_FLOOR)
        px[diagonal[i]] = curvature[i] + 2.0 * w_prox[i]
        q[i] = linear[i] - (w_soft[i] + 2.0 * w_prox[i])
        q[n + i] = q_torque[i] * demand[i]
    for i in range(n):
        stroke, gain, step = joints[i, K_STROKE], joints[i, K_GAIN], joints[i, K_PIVOT_STEP]
        c_prev = scale[i]
        # the rate limit: the pivot moves at most ``step`` per solve, inside the range
        pivot = stroke / (1.0 + math.sqrt(gain * c_prev))
        low = pivot - step
        if not low > pivot_min:
            low = pivot_min
        high = pivot + step
        if not high < pivot_max:
            high = pivot_max
        if low > high:
            low = high = pivot + step if pivot < pivot_min else pivot - step
        # stiffer (larger pivot) = less compliant
        c_low = ((stroke - high) / high) ** 2.0 / gain
        c_high = ((stroke - low) / low) ** 2.0 / gain
        bounds[i, 0], bounds[i, 1] = c_low, c_high
        lower[i] = c_low / c_prev
        upper[i] = c_high / c_prev
        # tangent rows of the true envelope at c_prev (conservative), shrunk
        piece_1 = shrink * joints[i, K_THETA] / (c_prev * joints[i, K_NOMINAL])
        piece_2 = shrink * joints[i, K_SPRING] / (math.sqrt(c_prev) * joints[i, K_NOMINAL])
        half = 0.5 * piece_2
        ax[slope_at[i, 0]] = piece_1
        ax[slope_at[i, 1]] = piece_1
        ax[slope_at[i, 2]] = half
        ax[slope_at[i, 3]] = half
        row = 2 * n + 4 * i
        upper[row] = 2.0 * piece_1
        upper[row + 1] = 2.0 * piece_1
        upper[row + 2] = 1.5 * piece_2
        upper[row + 3] = 1.5 * piece_2


@njit(cache=True)
def record(  # noqa: ANN201
    jacobian,  # noqa: ANN001
    x,  # noqa: ANN001
    solved: bool,
    scale,  # noqa: ANN001
    bounds,  # noqa: ANN001
    demand,  # noqa: ANN001
    joints,  # noqa: ANN001
    compliance,  # noqa: ANN001
    floats,  # noqa: ANN001
    flags,  # noqa: ANN001
    cartesian_compliance,  # noqa: ANN001
    objective_offset: float,
    w_tau: float,
    w_soft,  # noqa: ANN001
    w_prox,  # noqa: ANN001
    envelope_out,  # noqa: ANN001
    cartesian_stiffness,  # noqa: ANN001
):
    """The command of a solve: OSQP's solution if ``solved`` and finite, else the safe command
    (hold ``scale``, command the demand), checked against the true envelope.

    Args:
        jacobian: The frame Jacobian (6, n) [m/rad, -].
        x: OSQP's solution (2n,): relative compliance, torque / nominal.
        solved: OSQP reported an accepted status.
        scale: The previous compliance (n,) [rad/(N·m)].
        bounds: (n, 2) compliance box [rad/(N·m)] (absorbs OSQP's tolerance).
        demand: Torque demand (n,) [N·m].
        joints: Per-joint constants (``K_*``).
        compliance: (n,) written [rad/(N·m)].
        floats: (3, n) written: stiffness [N·m/rad], torque [N·m], pivot [m].
        flags: (3, n) written: torque cut, envelope corrected, rate limited.
        cartesian_compliance: (3, 3) written: ``J diag(c) J^T`` [m/N] (explicit sums).
        objective_offset: OSQP's objective value plus the constant terms the QP drops [-].
        w_tau: Torque weight [-].
        w_soft, w_prox: The regularisation weights of this solve (n,) [-].
        envelope_out: (n,) written: the true envelope at the commanded compliance [N·m].
        cartesian_stiffness: (3, 3) written if well conditioned: the inverse of
            ``cartesian_compliance`` [N/m] (adjugate / determinant).

    Returns:
        ``(accepted, objective, well_conditioned)``: whether the solution was used (False: the
        safe command), the objective [-] (NaN for the safe command) and whether the 3x3
        inverse was written (else the caller floors the eigenvalues).
    """
    n = scale.shape[0]
    accepted = solved
    if accepted:
        for k in range(2 * n):
            if not math.isfinite(x[k]):
                accepted = False
    for i in range(n):
        if accepted:
            value = x[i] * scale[i]
            if value < bounds[i, 0]:
                value = bounds[i, 0]
            if value > bounds[i, 1]:
                value = bounds[i, 1]
            torque = x[n + i] * joints[i, K_NOMINAL]
        else:
            value = scale[i]
            torque = demand[i]
        compliance[i] = value
        nominal = joints[i, K_NOMINAL]
        envelope = joints[i, K_THETA] / value  # the true envelope [N·m]
        spring = joints[i, K_SPRING] / math.sqrt(value)
        if spring < envelope:
            envelope = spring
        if nominal < envelope:
            envelope = nominal
        envelope_out[i] = envelope
        corrected = False
        if abs(torque) > envelope:
            corrected = accepted  # the safe command's cut is a torque cut
            torque = math.copysign(envelope, torque)
        floats[1, i] = torque
        flags[0, i] = abs(torque - demand[i]) > TORQUE_CUT_TOLERANCE * (nominal + abs(demand[i]))
        flags[1, i] = corrected
        low, high = bounds[i, 0], bounds[i, 1]
        tol = 1e-6 * high
        flags[2, i] = joints[i, K_PIVOT_STEP] < math.inf and (
            (value <= low + tol and low > joints[i, K_COMPLIANCE_MIN] + tol)
            or (value >= high - tol and high < joints[i, K_COMPLIANCE_MAX] - tol)
        )
        floats[0, i] = 1.0 / value
        floats[2, i] = joints[i, K_STROKE] / (1.0 + math.sqrt(joints[i, K_GAIN] * value))
    for a in range(3):
        for b in range(a, 3):
            total = 0.0
            for i in range(n):
                total += jacobian[a, i] * compliance[i] * jacobian[b, i]
            cartesian_compliance[a, b] = total
            cartesian_compliance[b, a] = total
    objective = math.nan
    if accepted:
        # the terms the QP drops: the constant, the torque match's, the regularisation's
        objective = objective_offset
        total = 0.0
        for i in range(n):
            total += w_prox[i]
        objective += total
        total = 0.0
        for i in range(n):
            scaled = demand[i] / joints[i, K_NOMINAL]
            total += scaled * scaled
        objective += w_tau * total
        total = 0.0
        for i in range(n):
            total += w_soft[i] * x[i]
        objective += total
        total = 0.0
        for i in range(n):
            step = x[i] - 1.0
            total += w_prox[i] * (step * step)
        objective -= total
    return accepted, objective, inverse_3x3(cartesian_compliance, cartesian_stiffness)


@njit(cache=True)
def inverse_3x3(matrix, out) -> bool:  # noqa: ANN001
    """Inverse of a symmetric PSD 3x3 by its adjugate into ``out``, if well conditioned
    (eigenvalues above ~1e-12 of the largest); False (``out`` untouched) otherwise."""
    a, b, c = matrix[0, 0], matrix[0, 1], matrix[0, 2]
    d, e, f = matrix[1, 1], matrix[1, 2], matrix[2, 2]
    co_a, co_b, co_c = d * f - e * e, c * e - b * f, b * e - c * d
    det = a * co_a + b * co_b + c * co_c
    trace = a + d + f
    if not det > 1e-24 * trace**3.0:
        return False
    co_d, co_e, co_f = a * f - c * c, b * c - a * e, a * d - b * b
    co_a, co_b, co_c = co_a / det, co_b / det, co_c / det
    co_d, co_e, co_f = co_d / det, co_e / det, co_f / det
    out[0, 0], out[0, 1], out[0, 2] = co_a, co_b, co_c
    out[1, 0], out[1, 1], out[1, 2] = co_b, co_d, co_e
    out[2, 0], out[2, 1], out[2, 2] = co_c, co_e, co_f
    return True
