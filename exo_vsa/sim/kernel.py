"""The simulator's compiled per-tick bank: every joint's sensors, cascade PI and actuator in
one loop, the implicit spring solve and the actuator update (numba, no fast-math).

:class:`~exo_vsa.sim.simulator.Simulator` calls three kernels per tick around Pinocchio:
:func:`control` -> ``aba`` + ``computeMinverse`` -> :func:`spring_solve` -> ``aba`` (midpoint)
-> :func:`advance`. They call the actuator kernels (:mod:`exo_vsa.actuator.kernels`) that
:class:`~exo_vsa.actuator.CascadePI` and :class:`~exo_vsa.actuator.DSOVSA` call, so the
simulator and the single-actuator classes run the same code. The equations are the simulator
module's docstring.

Per-joint work array ``joint`` (n, ``JOINT_COLUMNS``), SI units: ``J_*`` columns. Settings
vector ``sim`` (``SIM_*``). Log row ``row``: the simulator's ``_JOINT_COLUMNS`` blocks of n.
"""

from __future__ import annotations

import math

from exo_vsa._numba import njit
from exo_vsa.actuator import kernels as kn

# per-joint constants
J_RESOLUTION = 0  # motor encoder resolution [rad/pulse]
J_LOWER = 1  # range-of-motion stops [rad]
J_UPPER = 2
# per-joint inputs (held between allocator solves)
J_STIFFNESS = 3  # allocated stiffness [N·m/rad]
J_TORQUE_LIMIT = 4  # feed-forward bound [N·m]
# per-tick intermediates
J_E_POS = 5  # internal-gear acceleration without the spring [rad/s^2]
J_E_PIVOT = 6  # pivot acceleration without the spring [rad/s^2]
J_DAMPING = 7  # h k + c of the linearised spring [N·m·s/rad]
J_RHS = 8  # right-hand side of the spring solve [N·m]
J_SPRING = 9  # implicit spring torque s+ [N·m]
J_TORQUE = 10  # explicit spring torque at t (on the link) [N·m]
JOINT_COLUMNS = 11

SIM_OUTPUT_RESOLUTION = 0  # output encoder [rad/pulse]
SIM_ACTUATED = 1  # 1: actuators on
SIM_LIMITS = 2  # 1: range-of-motion stops on
SIM_LIMIT_STIFFNESS = 3  # [N·m/rad]
SIM_LIMIT_DAMPING = 4  # [N·m·s/rad]
SIM_MAX_SPEED = 5  # divergence bound [rad/s]
SIM_CONSTANTS = 6

# log row blocks (each n wide), the simulator's _JOINT_COLUMNS order
R_Q_EQ, R_TORQUE_FF, R_STIFFNESS, R_PIVOT, R_DEFLECTION, R_SPRING = 0, 1, 2, 3, 4, 5
R_PATIENT, R_LIMIT, R_CURRENT_1, R_CURRENT_2, R_SPEED_1, R_SPEED_2 = 6, 7, 8, 9, 10, 11
R_HARD_STOP, R_LIMIT_CONTACT, R_ENVELOPE_CUT, R_REJECTED, R_EXTERNAL, R_TORQUE_CUT = (
    12,
    13,
    14,
    15,
    16,
    17,
)


@njit(cache=True)
def _quantise(angle: float, resolution: float) -> float:
    """Encoder reading [rad] (floor to the resolution; 0 = ideal)."""
    if resolution == 0.0 or not math.isfinite(angle):
        return angle  # (numba's floor of NaN/inf would be a huge finite int64)
    return resolution * math.floor(angle / resolution)


@njit(cache=True)
def control(  # noqa: ANN201
    ctrl_c,  # noqa: ANN001
    ctrl_s,  # noqa: ANN001
    plant_c,  # noqa: ANN001
    plant_s,  # noqa: ANN001
    joint,  # noqa: ANN001
    q,  # noqa: ANN001
    v,  # noqa: ANN001
    q_eq,  # noqa: ANN001
    torque_ff,  # noqa: ANN001
    patient,  # noqa: ANN001
    index,  # noqa: ANN001
    sim,  # noqa: ANN001
    h: float,
    row,  # noqa: ANN001
    tau,  # noqa: ANN001
):
    """Sensors, feed-forward bound, cascade PIs, actuator derivatives, range-of-motion stops.

    Args:
        ctrl_c, ctrl_s: Controller constants and states (n rows, ``kernels.C_*``/``S_*``);
            the states are updated.
        plant_c, plant_s: Plant constants and states (n rows, ``P_*``; state
            ``[theta_pos, theta_pivot, rate_pos, rate_pivot]``).
        joint: Per-joint work array (``J_*``); writes the intermediates.
        q, v: Configuration [rad] and velocity [rad/s] of the model.
        q_eq, torque_ff: The task's equilibria [rad] and feed-forward torques [N·m] (n).
        patient: Patient joint torques [N·m] (n).
        index: (n, 2) q and v index of each actuated joint.
        sim: Settings (``SIM_*``).
        h: Tick [s].
        row: This tick's log row (written: commands, currents, speeds, flags, stops).
        tau: Joint torques other than the springs [N·m] (nv, written: patient + stops).
    """
    n = joint.shape[0]
    tau[:] = 0.0
    out_res = sim[SIM_OUTPUT_RESOLUTION]
    actuated = sim[SIM_ACTUATED] != 0.0
    limits = sim[SIM_LIMITS] != 0.0
    for i in range(n):
        iq, iv = index[i, 0], index[i, 1]
        qi, vi = q[iq], v[iv]
        # the allocator's envelope decision holds between solves: the feed-forward is bounded
        # by the torque the allocated stiffness can hold (envelope_use), flagged if cut
        bound, ff = joint[i, J_TORQUE_LIMIT], torque_ff[i]
        row[R_TORQUE_CUT * n + i] = 0.0
        if ff > bound or ff < -bound:
            ff = bound if ff > 0.0 else -bound
            row[R_TORQUE_CUT * n + i] = 1.0
        row[R_Q_EQ * n + i] = q_eq[i]
        row[R_TORQUE_FF * n + i] = ff
        row[R_STIFFNESS * n + i] = joint[i, J_STIFFNESS]
        row[R_PATIENT * n + i] = patient[i]
        if not actuated:
            for block in (R_CURRENT_1, R_CURRENT_2, R_SPEED_1, R_SPEED_2, R_HARD_STOP):
                row[block * n + i] = 0.0
            row[R_ENVELOPE_CUT * n + i] = 0.0
            row[R_REJECTED * n + i] = 0.0
        else:
            pc, state = plant_c[i], plant_s[i]
            theta_pos, angle, rate_pos, rate_pivot = state[0], state[1], state[2], state[3]
            rho, n1, n2 = pc[kn.P_RHO], pc[kn.P_N1], pc[kn.P_N2]
            res = joint[i, J_RESOLUTION]
            current_1, current_2, flags = kn.cascade_tick(
                ctrl_c[i],
                ctrl_s[i],
                joint[i, J_STIFFNESS],
                ff,
                q_eq[i],
                True,
                _quantise(n1 * (theta_pos + rho * angle), res),
                _quantise(n2 * (theta_pos - angle), res),
                _quantise(qi, out_res),
                vi,
            )
            acc_pos, acc_pivot, torque_link, contact, k_spring, c_spring = kn.plant_derivative(
                pc, theta_pos, angle, rate_pos, rate_pivot, current_1, current_2, qi, vi
            )
            joint[i, J_TORQUE] = torque_link
            joint[i, J_E_POS] = acc_pos + pc[kn.P_INV_PP] * torque_link
            joint[i, J_E_PIVOT] = acc_pivot + pc[kn.P_INV_PV] * torque_link
            damping = h * k_spring + c_spring
            joint[i, J_DAMPING] = damping
            joint[i, J_RHS] = torque_link + (c_spring - damping) * (vi - rate_pos)
            row[R_CURRENT_1 * n + i] = current_1
            row[R_CURRENT_2 * n + i] = current_2
            row[R_SPEED_1 * n + i] = n1 * (rate_pos + rho * rate_pivot)
            row[R_SPEED_2 * n + i] = n2 * (rate_pos - rate_pivot)
            row[R_HARD_STOP * n + i] = 1.0 if contact else 0.0
            row[R_ENVELOPE_CUT * n + i] = 1.0 if flags & kn.FLAG_ENVELOPE_CUT else 0.0
            row[R_REJECTED * n + i] = 1.0 if flags & kn.FLAG_REJECTED else 0.0
        # range-of-motion stops (explicit, stiff damped contact on the link)
        stop = 0.0
        if limits and qi < joint[i, J_LOWER]:
            stop = sim[SIM_LIMIT_STIFFNESS] * (joint[i, J_LOWER] - qi)
            stop -= sim[SIM_LIMIT_DAMPING] * (vi if vi < 0.0 else 0.0)
        elif limits and qi > joint[i, J_UPPER]:
            stop = sim[SIM_LIMIT_STIFFNESS] * (joint[i, J_UPPER] - qi)
            stop -= sim[SIM_LIMIT_DAMPING] * (vi if vi > 0.0 else 0.0)
        row[R_LIMIT * n + i] = stop
        row[R_LIMIT_CONTACT * n + i] = 1.0 if stop != 0.0 else 0.0
        row[R_EXTERNAL * n + i] = 0.0
        tau[iv] = patient[i] + stop


@njit(cache=True)
def spring_solve(  # noqa: ANN201
    minv,  # noqa: ANN001
    acc,  # noqa: ANN001
    plant_c,  # noqa: ANN001
    joint,  # noqa: ANN001
    index,  # noqa: ANN001
    h: float,
    tau,  # noqa: ANN001
    matrix,  # noqa: ANN001
    q,  # noqa: ANN001
    v,  # noqa: ANN001
    q_mid,  # noqa: ANN001
    v_mid,  # noqa: ANN001
):
    """The implicit spring torques ``s+`` (simulator module docstring) and the links' first
    acceleration.

    Solves ``((h D)^-1 + A + M^-1_aa) s = (h D)^-1 rhs`` (symmetric positive definite: D > 0 is
    the springs' damping) by Cholesky, then adds ``M^-1[:, a] s`` to ``acc`` and ``s`` to
    ``tau``.

    Args:
        minv: The model's inverse mass matrix (nv, nv) [1/(kg·m^2)] (Pinocchio).
        acc: ``aba`` under ``tau`` (nv) [rad/s^2]; updated in place to include the springs.
        plant_c: Plant constants (n rows).
        joint: Per-joint work array (``J_*``): reads the intermediates, writes ``J_SPRING``.
        index: (n, 2) q and v index of each actuated joint.
        h: Tick [s].
        tau: Joint torques other than the springs (nv); the springs are added.
        matrix: (n, n) scratch.
        q, v, q_mid, v_mid: As :func:`midpoint` (called with the updated ``acc``).

    Returns:
        -1, or the joint whose row made the system not positive definite (a NaN, or a spring
        without any damping: ``h k + c = 0``).
    """
    n = joint.shape[0]
    for i in range(n):
        vi = index[i, 1]
        for j in range(n):
            matrix[i, j] = minv[vi, index[j, 1]]
        hd = h * joint[i, J_DAMPING]
        if not hd > 0.0:
            return i  # no damping at all (DynamicsParams with zero damping) or NaN
        joint[i, J_SPRING] = (joint[i, J_RHS] - hd * (acc[vi] - joint[i, J_E_POS])) / hd
        matrix[i, i] += 1.0 / hd + plant_c[i, kn.P_INV_PP]
    # Cholesky factorisation in place (lower triangle) and the two triangular solves
    for j in range(n):
        pivot = matrix[j, j]
        for k in range(j):
            pivot -= matrix[j, k] * matrix[j, k]
        if not pivot > 0.0:
            return j
        pivot = math.sqrt(pivot)
        matrix[j, j] = pivot
        for i in range(j + 1, n):
            value = matrix[i, j]
            for k in range(j):
                value -= matrix[i, k] * matrix[j, k]
            matrix[i, j] = value / pivot
    for i in range(n):
        value = joint[i, J_SPRING]
        for k in range(i):
            value -= matrix[i, k] * joint[k, J_SPRING]
        joint[i, J_SPRING] = value / matrix[i, i]
    for i in range(n - 1, -1, -1):
        value = joint[i, J_SPRING]
        for k in range(i + 1, n):
            value -= matrix[k, i] * joint[k, J_SPRING]
        joint[i, J_SPRING] = value / matrix[i, i]
    nv = acc.shape[0]
    for i in range(n):
        vi, spring_i = index[i, 1], joint[i, J_SPRING]
        tau[vi] += spring_i
        for r in range(nv):
            acc[r] += minv[r, vi] * spring_i
    midpoint(q, v, acc, h, q_mid, v_mid)
    return -1


@njit(cache=True)
def midpoint(q, v, acc, h: float, q_mid, v_mid) -> None:  # noqa: ANN001
    """The explicit midpoint's half step: ``v_mid = v + h/2 acc``, ``q_mid = q + h/2 v``
    [rad/s, rad] (nq = nv: ``q + h v`` integrates the configuration)."""
    half = 0.5 * h
    for r in range(v.shape[0]):
        v_mid[r] = v[r] + half * acc[r]
        q_mid[r] = q[r] + half * v[r]


@njit(cache=True)
def advance(  # noqa: ANN201
    plant_c,  # noqa: ANN001
    plant_s,  # noqa: ANN001
    joint,  # noqa: ANN001
    index,  # noqa: ANN001
    h: float,
    sim,  # noqa: ANN001
    t: float,
    q,  # noqa: ANN001
    v,  # noqa: ANN001
    v_mid,  # noqa: ANN001
    acc,  # noqa: ANN001
    q_new,  # noqa: ANN001
    v_new,  # noqa: ANN001
    row,  # noqa: ANN001
    state_row,  # noqa: ANN001
):
    """Close the tick: the links' midpoint step, the actuators' semi-implicit Euler step under
    the implicit spring torque, the log (pivots, deflections, springs, ``t, q, v, acc`` at t)
    and the divergence check.

    Args:
        plant_c, plant_s: Plant constants and states (n rows); the states are advanced.
        joint: Per-joint work array (``J_*``).
        index: (n, 2) q and v index of each actuated joint.
        h: Tick [s].
        sim: Settings (``SIM_*``).
        t: Time at the start of the tick [s].
        q, v: Configuration [rad] and velocity [rad/s] at t.
        v_mid: Midpoint velocity [rad/s].
        acc: Midpoint acceleration [rad/s^2] (``aba`` at the midpoint).
        q_new, v_new: Written: the state at t + h.
        row: This tick's log row.
        state_row: Written: ``t, q, v, acc``.

    Returns:
        -1, or the first diverged rate: ``i < n`` the actuator of joint ``i``, ``n + j`` the
        model's velocity ``j`` (beyond ``SIM_MAX_SPEED``, or NaN).
    """
    n, nv = joint.shape[0], v.shape[0]
    limit_speed = sim[SIM_MAX_SPEED]
    actuated = sim[SIM_ACTUATED] != 0.0
    for i in range(n):
        pc, state = plant_c[i], plant_s[i]
        spring_i = joint[i, J_SPRING] if actuated else 0.0
        # logged at time t, like q, v and the commands (before the actuator update)
        row[R_PIVOT * n + i] = kn.lever_of(pc[kn.P_R0], state[1])
        row[R_DEFLECTION * n + i] = q[index[i, 0]] - state[0]
        row[R_SPRING * n + i] = spring_i
        if actuated:
            rate_pos = state[2] + h * (joint[i, J_E_POS] - pc[kn.P_INV_PP] * spring_i)
            rate_pivot = state[3] + h * (joint[i, J_E_PIVOT] - pc[kn.P_INV_PV] * spring_i)
            if not (abs(rate_pos) < limit_speed and abs(rate_pivot) < limit_speed):
                return i
            state[0] += h * rate_pos
            state[1] += h * rate_pivot
            state[2] = rate_pos
            state[3] = rate_pivot
    state_row[0] = t
    for r in range(nv):
        v_new[r] = v[r] + h * acc[r]
        q_new[r] = q[r] + h * v_mid[r]
        state_row[1 + r] = q[r]
        state_row[1 + nv + r] = v[r]
        state_row[1 + 2 * nv + r] = acc[r]
    for r in range(nv):
        if not abs(v_new[r]) < limit_speed:
            return n + r
    return -1
