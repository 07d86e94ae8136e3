"""The allocator's compiled per-solve arithmetic: the QP OSQP solves, and the solution's record.

:meth:`ImpedanceAllocator.solve <exo_vsa.allocation.ImpedanceAllocator.solve>` hands the
arithmetic of a solve to two functions (numba, no fast-math; ``NUMBA_DISABLE_JIT=1`` runs them as
Python):

- :func:`fill` assembles this solve's QP (:mod:`exo_vsa.allocation.problem`) into the OSQP
  buffers: the only assembly of the QP (``ImpedanceAllocator.build`` reads these buffers back);
- :func:`record` turns OSQP's solution (or the safe command) into the per-joint command and
  its flags, checked against the true envelope.

Data, by name: ``joints`` (:data:`~exo_vsa.allocation.records.JOINT`, one record per joint),
``actuators`` (:data:`~exo_vsa.actuator.records.ACTUATOR`, same order), ``s``
(:data:`~exo_vsa.allocation.records.SETTINGS`), ``qp`` (:func:`~exo_vsa.allocation.records.
qp_dtype`) and ``out`` (:func:`~exo_vsa.allocation.records.command_dtype`). The entry points
take the single records as one-record arrays (``settings``, ``buffers``, ``command``): numba
types an array argument from a cache, a bare record (``np.void``) afresh on every call (about
4 us each, measured). The laws (pivot, stiffness, envelope) are :mod:`exo_vsa.actuator.laws`.
The decision vector is ``x = (c_1/c_prev,1 .. c_n/c_prev,n, tau_1/tau_nom,1 .. tau_n/tau_nom,n)``.
"""

from __future__ import annotations

import math

import numpy as np

from exo_vsa._numba import njit
from exo_vsa.actuator import laws
from exo_vsa.allocation.envelope import tangent_slopes
from exo_vsa.allocation.osqp_capi import update_and_solve
from exo_vsa.allocation.problem import PROXIMAL_FLOOR, PROXIMAL_GAIN_MAX, SOFTNESS_KAPPA

#: A torque differing from its demand by more than this fraction of the nominal torque (plus
#: 1e-3 of the demand) is reported as "cut" (about 0.056 N·m for the prototype).
TORQUE_CUT_TOLERANCE = 1e-3


# ============================================================================== assembly
@njit(cache=True)
def fill(joints, actuators, settings, buffers, sqrt_stiffness, jacobian, wrench, joint_torque):  # noqa: ANN001, ANN201
    """This solve's QP values, linearised at the previous compliance ``joints.scale``.

    Args:
        joints: Per-joint records; reads the constants, ``scale`` and the joint target;
            writes ``demand``, the compliance box and the regularisation weights.
        actuators: The actuators' constants, one record per joint.
        settings: The settings (one record); writes ``constant`` (the objective's constant).
        buffers: The OSQP buffers (one record), written (``l`` of the tangent rows and A's ±1
            entries untouched).
        sqrt_stiffness: ``K_d^1/2`` (3, 3) [N^0.5/m^0.5].
        jacobian: The frame Jacobian (6, n) [m/rad, -] (its linear rows enter the match).
        wrench: Wrench at the frame (6,) [N, N·m] (zeros: none).
        joint_torque: Joint torque feed-forward (n,) [N·m] (zeros: none).
    """
    n, s, qp = joints.shape[0], settings[0], buffers[0]
    for i in range(n):
        demand = joint_torque[i]
        for k in range(6):
            demand += jacobian[k, i] * wrench[k]
        joints[i].demand = demand
    swivel_terms(joints, s, jacobian)
    if s.symmetric_weight > 0.0:
        symmetric_terms(joints, s, qp, sqrt_stiffness, jacobian)
    gram(qp, sqrt_stiffness, jacobian)
    nominal_compliances(joints, actuators, s, qp)
    match_terms(joints, s, qp)
    regularise(joints, s, qp)
    constant = s.target_constant + s.symmetric_constant + determinacy_constant(joints, s)
    for i in range(n):
        demand = joints[i].demand
        qp.q[n + i] = (-2.0 * s.torque_weight / actuators[i].nominal_torque) * demand
        relative = demand / actuators[i].nominal_torque
        constant += s.torque_weight * relative * relative + joints[i].w_prox
        constraint_rows(joints[i], actuators[i], s, qp, i)
    s.constant = constant


@njit(cache=True)
def projector(sqrt_stiffness, out) -> None:  # noqa: ANN001
    """``out`` (3, 3): the projector onto the range of K_d from K_d^1/2 (symmetric PSD), the
    eigenvectors whose eigenvalue is above 1e-15 of the largest (``numpy.linalg.pinv``'s
    cut-off)."""
    eigenvalues, vectors = np.linalg.eigh(0.5 * (sqrt_stiffness + sqrt_stiffness.T))
    cut = 1e-15 * max(abs(eigenvalues[0]), abs(eigenvalues[2]))
    for r in range(3):
        for c in range(3):
            total = 0.0
            for k in range(3):
                if abs(eigenvalues[k]) > cut:
                    total += vectors[r, k] * vectors[c, k]
            out[r, c] = total


@njit(cache=True)
def _product_3(left, right, out) -> None:  # noqa: ANN001
    """``out = left @ right[:3]`` for a (3, 3) ``left`` and (>= 3, n) ``right`` (explicit
    sums: no BLAS kernel's alignment-dependent rounding)."""
    for r in range(3):
        for i in range(out.shape[1]):
            total = 0.0
            for m in range(3):
                total += left[r, m] * right[m, i]
            out[r, i] = total


@njit(cache=True)
def symmetric_terms(joints, s, qp, sqrt_stiffness, jacobian) -> None:  # noqa: ANN001
    """The linearised stiffness-relative error (``problem`` module) at ``joints.scale``:
    writes ``qp.symmetric_hessian`` (H2), ``joints.symmetric_linear`` (b2) and
    ``s.symmetric_constant`` (w_S times the constant).

    With W = K_d^1/2 J (3, n) and M0 = W diag(c_prev) W^T: M0^+ from its eigenvalues above
    1e-9 of the largest, z = M0^+ W, H2 = (z^T z) * (z^T z) (elementwise),
    b2_i = z_i^T (2 M0^+ - P) z_i and the constant ||2 M0^+ - P||_F^2, P = ``qp.projector``.
    """
    n = joints.shape[0]
    weighted = np.empty((3, n))
    _product_3(sqrt_stiffness, jacobian, weighted)
    m0 = np.empty((3, 3))
    for r in range(3):
        for c in range(3):
            total = 0.0
            for i in range(n):
                total += weighted[r, i] * joints[i].scale * weighted[c, i]
            m0[r, c] = total
    eigenvalues, vectors = np.linalg.eigh(m0)
    cut = 1e-9 * max(eigenvalues[2], 1e-300)
    inverse = np.zeros((3, 3))
    for k in range(3):
        if eigenvalues[k] > cut:
            for r in range(3):
                for c in range(3):
                    inverse[r, c] += vectors[r, k] * vectors[c, k] / eigenvalues[k]
    z = np.empty((3, n))
    _product_3(inverse, weighted, z)
    constant = 0.0
    target = np.empty((3, 3))
    for r in range(3):
        for c in range(3):
            target[r, c] = 2.0 * inverse[r, c] - qp.projector[r, c]
            constant += target[r, c] * target[r, c]
    for i in range(n):
        for j in range(i, n):
            total = 0.0
            for k in range(3):
                total += z[k, i] * z[k, j]
            qp.symmetric_hessian[i, j] = total * total
            qp.symmetric_hessian[j, i] = total * total
        linear = 0.0
        for r in range(3):
            for c in range(3):
                linear += z[r, i] * target[r, c] * z[c, i]
        joints[i].symmetric_linear = linear
    s.symmetric_constant = s.symmetric_weight * constant


@njit(cache=True)
def swivel_terms(joints, s, jacobian) -> None:  # noqa: ANN001
    """The swivel residual and its gradient (``problem`` module) at ``joints.scale``:
    ``k_n = sum n_i^2 / c_i`` along the unit null vector ``n`` of the translational Jacobian
    (3, 4), by its cofactors (the 3x3 minors of the other columns, alternating signs). Off
    (``s.swivel_weight`` 0) without a swivel target (``s.swivel_target`` 0: no target, a zero
    weight, a free hand direction, not four joints), or near a singularity: the smallest
    singular value of J at or below 1e-6 of the largest (from the eigenvalues of J J^T)."""
    n = joints.shape[0]
    s.swivel_weight = 0.0
    s.swivel_residual = 0.0
    for i in range(n):
        joints[i].swivel_gradient = 0.0
    if not s.swivel_target > 0.0 or n != 4:
        return
    outer = np.empty((3, 3))
    for r in range(3):
        for c in range(3):
            total = 0.0
            for i in range(4):
                total += jacobian[r, i] * jacobian[c, i]
            outer[r, c] = total
    squares = np.linalg.eigvalsh(outer)  # singular values squared, ascending
    if not squares[0] > 1e-12 * squares[2]:
        return
    null = np.empty(4)
    for i in range(4):
        # the other three columns, in order
        a = 1 if i == 0 else 0
        b = 2 if i <= 1 else 1
        c = 3 if i <= 2 else 2
        minor = (
            jacobian[0, a] * (jacobian[1, b] * jacobian[2, c] - jacobian[2, b] * jacobian[1, c])
            - jacobian[0, b] * (jacobian[1, a] * jacobian[2, c] - jacobian[2, a] * jacobian[1, c])
            + jacobian[0, c] * (jacobian[1, a] * jacobian[2, b] - jacobian[2, a] * jacobian[1, b])
        )
        null[i] = minor if i % 2 == 0 else -minor
    norm2 = 0.0
    for i in range(4):
        norm2 += null[i] * null[i]
    swivel = 0.0
    for i in range(4):
        share = null[i] * null[i] / norm2 / joints[i].scale  # n_i^2 k_i [N·m/rad]
        joints[i].swivel_gradient = share
        swivel += share
    for i in range(4):
        joints[i].swivel_gradient = -joints[i].swivel_gradient / swivel
    s.swivel_residual = math.log(swivel / s.swivel_target)
    s.swivel_weight = s.swivel_gain


@njit(cache=True)
def compliances(actuators, pivot, out) -> None:  # noqa: ANN001
    """``out[i]``: the compliance [rad/(N·m)] of actuator ``i`` at ``pivot[i]`` [m]."""
    for i in range(actuators.shape[0]):
        out[i] = laws.compliance(actuators[i], pivot[i])


@njit(cache=True)
def adapt_proximal(joints, compliance) -> None:  # noqa: ANN001
    """Per joint: x4 the proximal gain when this solve's log step ``ln(c / c_prev)`` reverses
    the last one, else x0.8, bounded to [1, ``PROXIMAL_GAIN_MAX``]; records the step
    (``AllocatorSettings``)."""
    for i in range(joints.shape[0]):
        j = joints[i]
        step = math.log(compliance[i] / j.scale)
        gain = 4.0 * j.proximal_gain if step * j.last_step < -1e-18 else 0.8 * j.proximal_gain
        j.proximal_gain = min(max(gain, 1.0), PROXIMAL_GAIN_MAX)
        j.last_step = step


@njit(cache=True)
def nominal_compliances(joints, actuators, s, qp) -> None:  # noqa: ANN001
    """Each joint's nominal compliance of the log pull [rad/(N·m)]: the target's, or the
    rule ``1 / clip(j_i^T K_d j_i, k_floor, k_max)`` (``target`` module) with ``k_floor`` the
    softest stiffness whose envelope holds the demand (``laws.stiffness_for_torque``) and
    ``j_i^T K_d j_i = gram[i, i]``."""
    for i in range(joints.shape[0]):
        j = joints[i]
        if j.nominal_given > 0.0:
            j.nominal = j.nominal_given
            continue
        floor = laws.stiffness_for_torque(actuators[i], abs(j.demand) / s.shrink)
        value = qp.gram[i, i]
        value = floor if value < floor else value
        if not value > 0.0:  # no target, no torque: the softest end
            j.nominal = j.compliance_max
        else:
            j.nominal = min(max(1.0 / value, j.compliance_min), j.compliance_max)


@njit(cache=True)
def determinacy_constant(joints, s) -> float:  # noqa: ANN001
    """Constant of the nominal-pull and swivel terms (``problem`` module) [-]."""
    constant = 0.0
    for i in range(joints.shape[0]):
        offset = math.log(joints[i].scale / joints[i].nominal) - 1.0
        constant += s.nominal_weight * offset * offset
    swivel = s.swivel_residual + 1.0
    return constant + s.swivel_weight * swivel * swivel


@njit(cache=True)
def gram(qp, sqrt_stiffness, jacobian) -> None:  # noqa: ANN001
    """``qp.gram = (K^1/2 J)^T (K^1/2 J)`` [N·m/rad] (explicit sums: the result does not
    depend on a BLAS kernel's memory alignment)."""
    n = jacobian.shape[1]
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
            qp.gram[r, c] = total
            qp.gram[c, r] = total


@njit(cache=True)
def match_terms(joints, s, qp) -> None:  # noqa: ANN001
    """The match terms in relative compliance: P's compliance block, and per joint the
    diagonal ``curvature``, the ``linear`` term and the ``share`` of constrained compliance
    (Cartesian, stiffness-relative and joint-stiffness matches, ``problem`` module)."""
    w_cart2, w_sym = 2.0 * s.cartesian_weight, s.symmetric_weight
    w_swivel2, w_nominal2 = 2.0 * s.swivel_weight, 2.0 * s.nominal_weight
    for position in range(qp.pair_row.shape[0]):
        r, c = qp.pair_row[position], qp.pair_column[position]
        scales = joints[r].scale * joints[c].scale
        value = w_cart2 * qp.gram[r, c] * qp.gram[r, c] * scales
        if w_sym > 0.0:
            value += 2.0 * w_sym * qp.symmetric_hessian[r, c] * scales
        value += w_swivel2 * joints[r].swivel_gradient * joints[c].swivel_gradient
        qp.px[position] = value
    for i in range(joints.shape[0]):
        j = joints[i]
        x = j.scale * qp.gram[i, i]
        share, curvature, linear = x, w_cart2 * x * x, -w_cart2 * x
        if w_sym > 0.0:
            curvature += 2.0 * w_sym * qp.symmetric_hessian[i, i] * j.scale * j.scale
            linear -= 2.0 * w_sym * j.symmetric_linear * j.scale
            share += w_sym * j.scale * math.sqrt(qp.symmetric_hessian[i, i])
        if s.joint_target:
            gain = j.scale * j.joint_stiffness
            curvature += 2.0 * j.joint_weight * gain * gain
            linear -= 2.0 * j.joint_weight * gain
            share += j.joint_weight * gain
        # log pull w_n (ln c - ln c_nom)^2, ln c ~ ln c_prev + (xc - 1) (Gauss-Newton)
        curvature += w_nominal2
        linear += w_nominal2 * (math.log(j.scale / j.nominal) - 1.0)
        # swivel w (r + g^T (xc - 1))^2 with sum(g) = -1: w (g^T xc + r + 1)^2
        gradient = j.swivel_gradient
        curvature += w_swivel2 * gradient * gradient
        linear += w_swivel2 * (s.swivel_residual + 1.0) * gradient
        j.share, j.curvature, j.linear = share, curvature, linear


@njit(cache=True)
def regularise(joints, s, qp) -> None:  # noqa: ANN001
    """Softness push on free joints and the proximal term (``problem`` module): writes each
    joint's ``w_soft``, ``w_prox``, P's diagonal and the compliance half of ``q``."""
    for i in range(joints.shape[0]):
        j = joints[i]
        j.w_soft = s.softness_weight / (1.0 + (j.share / SOFTNESS_KAPPA) ** 4.0)
        j.w_prox = s.proximal_weight * j.proximal_gain * (j.curvature + PROXIMAL_FLOOR)
        qp.px[j.diagonal_at] = j.curvature + 2.0 * j.w_prox
        qp.q[i] = j.linear - (j.w_soft + 2.0 * j.w_prox)


@njit(cache=True)
def compliance_box(j, a, s, compliance: float) -> tuple[float, float]:  # noqa: ANN001
    """Compliance box [rad/(N·m)] of the next solve from ``compliance``: the pivot range and
    the rate limit (the pivot moves at most ``j.pivot_step`` per solve). If the pivot lies
    outside the range and one step cannot reach it (e.g. the first tick), the box is the single
    point one step toward the range."""
    pivot = laws.pivot_for_compliance(a, compliance)
    low = pivot - j.pivot_step
    if not low > s.pivot_min:
        low = s.pivot_min
    high = pivot + j.pivot_step
    if not high < s.pivot_max:
        high = s.pivot_max
    if low > high:
        low = high = pivot + j.pivot_step if pivot < s.pivot_min else pivot - j.pivot_step
    return laws.compliance(a, high), laws.compliance(a, low)  # stiffer = less compliant


@njit(cache=True)
def compliance_boxes(joints, actuators, settings, compliance, bounds) -> None:  # noqa: ANN001
    """:func:`compliance_box` of every joint into ``bounds`` (n, 2) [rad/(N·m)]."""
    for i in range(joints.shape[0]):
        low, high = compliance_box(joints[i], actuators[i], settings[0], compliance[i])
        bounds[i, 0], bounds[i, 1] = low, high


@njit(cache=True)
def constraint_rows(j, a, s, qp, i: int) -> None:  # noqa: ANN001
    """Joint ``i``'s compliance box row and its tangent rows of the envelope at ``j.scale``
    (:mod:`exo_vsa.allocation.envelope`)."""
    scale = j.scale
    low, high = compliance_box(j, a, s, scale)
    if j.stiffness_floor > 0.0:  # the springs at least as stiff as the active joint stiffness
        floor = 1.0 / j.stiffness_floor
        high = low if floor < low else (floor if floor < high else high)
    j.compliance_low, j.compliance_high = low, high
    qp.l[i] = low / scale
    qp.u[i] = high / scale
    stop, spring = tangent_slopes(a, scale, s.shrink)
    # headroom for torque rendered on top of the demand (a hybrid field's active part): the
    # rows hold |tau| + headroom, at most what the box's stiffest end can hold at tau = 0
    stiffest = low / scale
    feasible = min(stop * (2.0 - stiffest), spring * (1.5 - 0.5 * stiffest))
    headroom = min(j.headroom / a.nominal_torque, max(feasible, 0.0))
    for side in range(2):  # the rows of +tau and -tau
        qp.ax[j.stop_slope_at[side]] = stop
        qp.u[j.stop_row[side]] = 2.0 * stop - headroom
        qp.ax[j.spring_slope_at[side]] = 0.5 * spring
        qp.u[j.spring_row[side]] = 1.5 * spring - headroom


# ============================================================================== command
@njit(cache=True)
def solve(  # noqa: PLR0913
    joints,  # noqa: ANN001
    actuators,  # noqa: ANN001
    settings,  # noqa: ANN001
    buffers,  # noqa: ANN001
    sqrt_stiffness,  # noqa: ANN001
    jacobian,  # noqa: ANN001
    wrench,  # noqa: ANN001
    joint_torque,  # noqa: ANN001
    calls,  # noqa: ANN001
    cold: bool,
    zero_x,  # noqa: ANN001
    zero_y,  # noqa: ANN001
    x,  # noqa: ANN001
    no_x,  # noqa: ANN001
    info_words,  # noqa: ANN001
    info_reals,  # noqa: ANN001
    info_layout,  # noqa: ANN001
    command,  # noqa: ANN001
    result,  # noqa: ANN001
) -> None:
    """One whole solve in one compiled call: :func:`fill`, OSQP's update and solve through its
    C API (:func:`~exo_vsa.allocation.osqp_capi.update_and_solve` on the set-up solver
    ``calls`` describes), :func:`record` of its solution (``x``, a view of OSQP's; ``no_x``
    when nothing was solved) and, if it was used, :func:`adapt_proximal`.

    Args:
        joints ... joint_torque: As for :func:`fill`.
        calls, cold, zero_x, zero_y: As for ``update_and_solve`` (:class:`~exo_vsa.
            allocation.osqp_capi.Engine`'s ``calls`` and ``zeros``).
        info_words, info_reals, info_layout: OSQP's info struct as words and reals, and where
            its fields are (:data:`~exo_vsa.allocation.osqp_capi.INFO_LAYOUT`).
        command: The command (one record), written.
        result: One :data:`~exo_vsa.allocation.records.SOLVE_RESULT` record, written.
    """
    fill(joints, actuators, settings, buffers, sqrt_stiffness, jacobian, wrench, joint_torque)
    qp, where, out = buffers[0], info_layout[0], result[0]
    code, stage = update_and_solve(calls, qp.px, qp.ax, qp.q, qp.l, qp.u, zero_x, zero_y, cold)
    ran = stage == 2  # the solve itself ran (its status is fresh, even after a non-zero exit)
    out.code, out.stage = code, stage
    out.status = info_words[where.status] if ran else 0
    out.iterations = info_words[where.iterations] if ran else 0
    out.osqp_objective = info_reals[where.objective] if ran else math.nan
    out.update_time = info_reals[where.update_time] if ran else 0.0
    out.solve_time = info_reals[where.solve_time] if ran else 0.0
    found = code == 0 and out.status == where.solved
    accepted, objective, conditioned = record(
        joints,
        actuators,
        settings,
        jacobian,
        x if code == 0 else no_x,
        found,
        out.osqp_objective,
        command,
    )
    if accepted:
        adapt_proximal(joints, command[0].compliance)
    out.accepted = 1 if accepted else 0
    out.objective = objective
    out.conditioned = 1 if conditioned else 0


@njit(cache=True)
def record(joints, actuators, settings, jacobian, x, solved: bool, obj_val: float, command):  # noqa: ANN001, ANN201
    """The command of a solve: OSQP's solution if ``solved`` and finite, else the safe command
    (hold ``joints.scale``, command the demand), checked against the true envelope.

    Args:
        joints, actuators, settings: As for :func:`fill`, after it.
        jacobian: The frame Jacobian (6, n) [m/rad, -].
        x: OSQP's solution (2n,) (any finite values if not ``solved``).
        solved: OSQP reported an accepted status.
        obj_val: OSQP's objective value [-].
        command: The command (one record), written.

    Returns:
        ``(accepted, objective, well_conditioned)``: whether the solution was used (False: the
        safe command), the objective [-] (NaN for the safe command) and whether
        ``out.cartesian_stiffness`` was written (else the caller floors the eigenvalues).
    """
    n, s, out = joints.shape[0], settings[0], command[0]
    accepted = solved
    for k in range(2 * n):
        if not math.isfinite(x[k]):
            accepted = False
    for i in range(n):
        joint_command(joints[i], actuators[i], x, accepted, out, i)
    for r in range(3):
        for c in range(r, 3):
            total = 0.0
            for i in range(n):
                total += jacobian[r, i] * out.compliance[i] * jacobian[c, i]
            out.cartesian_compliance[r, c] = total
            out.cartesian_compliance[c, r] = total
    objective = reported_objective(joints, s, x, obj_val) if accepted else math.nan
    return accepted, objective, inverse_3x3(out.cartesian_compliance, out.cartesian_stiffness)


@njit(cache=True)
def joint_command(j, a, x, accepted: bool, out, i: int) -> None:  # noqa: ANN001
    """Joint ``i``'s command into ``out``: compliance inside its box, torque inside the true
    envelope (:func:`exo_vsa.actuator.laws.torque_envelope`), the flags."""
    n = x.shape[0] // 2
    if accepted:
        value = x[i] * j.scale
        value = j.compliance_low if value < j.compliance_low else value
        value = j.compliance_high if value > j.compliance_high else value
        torque = x[n + i] * a.nominal_torque
    else:
        value = j.scale
        torque = j.demand
    stiffness = 1.0 / value
    envelope = laws.torque_envelope(a, stiffness)
    corrected = False
    if abs(torque) > envelope:
        corrected = accepted  # the safe command's cut is a torque cut
        torque = math.copysign(envelope, torque)
    tolerance = TORQUE_CUT_TOLERANCE * (a.nominal_torque + abs(j.demand))
    out.compliance[i] = value
    out.stiffness[i] = stiffness
    out.torque[i] = torque
    out.pivot[i] = laws.pivot_for_compliance(a, value)
    out.torque_demand[i] = j.demand
    out.envelope[i] = envelope
    out.torque_cut[i] = abs(torque - j.demand) > tolerance
    out.envelope_corrected[i] = corrected
    out.rate_limited[i] = rate_limited(j, value)


@njit(cache=True)
def rate_limited(j, compliance: float) -> bool:  # noqa: ANN001
    """Whether ``compliance`` [rad/(N·m)] sits on a rate-limit bound (not the range's)."""
    low, high = j.compliance_low, j.compliance_high
    tol = 1e-6 * high
    return j.pivot_step < math.inf and (
        (compliance <= low + tol and low > j.compliance_min + tol)
        or (compliance >= high - tol and high < j.compliance_max - tol)
    )


@njit(cache=True)
def reported_objective(joints, s, x, obj_val: float) -> float:  # noqa: ANN001
    """The objective without the softness and proximal terms [-]: OSQP's value plus the
    constant the QP drops, minus the regularisation at ``x``."""
    objective = obj_val + s.constant
    for i in range(joints.shape[0]):
        step = x[i] - 1.0
        objective += joints[i].w_soft * x[i] - joints[i].w_prox * (step * step)
    return objective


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
