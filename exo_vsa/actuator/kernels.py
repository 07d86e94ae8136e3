"""Compiled per-tick kernels of the DSO-VSA: the cascade PI tick and the plant derivative.

These are the only implementation of the per-tick physics and control: :class:`CascadePI` and
:class:`DSOVSA` call them one actuator at a time, and the simulator's bank kernel
(:mod:`exo_vsa.sim.kernel`) calls the same functions for every joint in one compiled loop.
They are plain float arithmetic compiled by numba (no fast-math: the results equal the
interpreted code's to the last bit; ``NUMBA_DISABLE_JIT=1`` runs them as Python). Why numba: at
four joints and 1 kHz the interpreter's per-operation cost, not the arithmetic, was 60 % of a
tick (``bench/tick.py``).

Layouts. Each actuator is described by a constant vector (built once from the frozen
parameters, :func:`controller_constants` / :func:`plant_constants`) and a state vector; the
index names below are the layouts (SI units throughout, as the classes document them).

``law`` selects the spring law: 0 the DSO-VSA (stiffness independent of the deflection), 1 the
coupled baseline of :mod:`exo_vsa.actuator.coupled` (AwAS-II's law).
"""

from __future__ import annotations

import math

from exo_vsa._numba import njit

_PI = math.pi
_INF = math.inf

LAW_DSO = 0
LAW_COUPLED = 1

# ---------------------------------------------------------------- controller constants (C_*)
C_RATIO_RING = 0
C_RATIO_SUN = 1
C_GEAR_RADIUS = 2
C_LEVER_GAIN = 3
C_STROKE = 4
C_NOMINAL_TORQUE = 5
C_DEFLECTION_MECH = 6
C_SPRING_COMPRESSION = 7
C_OUTPUT_RADIUS = 8
C_KS = 9
C_DT = 10
C_RHO = 11
C_ALPHA = 12
C_ONE_MINUS_ALPHA = 13
C_BLEND = 14
C_PIVOT_KP = 15
C_PIVOT_KI = 16
C_RATE_LIMIT = 17
C_PIVOT_STEP = 18
C_MIN_STIFFNESS = 19
C_ENVELOPE_MARGIN = 20
C_DEFLECTION_KP = 21
C_DEFLECTION_KI = 22
C_DECELERATION_2 = 23
C_VELOCITY_TI = 24
C_KV_1 = 25
C_KV_2 = 26
C_IMAX_1 = 27
C_IMAX_2 = 28
C_WMAX_1 = 29
C_WMAX_2 = 30
C_LAW = 31
CONTROLLER_CONSTANTS = 32

# ---------------------------------------------------------------- controller state (S_*)
S_INT_PIVOT = 0  # pivot loop integrator [rad/s]
S_INT_POS = 1  # deflection/position loop integrator [rad/s]
S_RATE_PIVOT_PREV = 2  # last pivot rate reference [rad/s]
S_INT_V_1 = 3  # inner velocity loop integrators [A]
S_INT_V_2 = 4
S_PREV_PHI_1 = 5  # last encoder readings [rad]
S_PREV_PHI_2 = 6
S_HAS_PREV = 7  # 1 once an encoder reading was seen
S_OMEGA_1 = 8  # filtered motor rate estimates [rad/s]
S_OMEGA_2 = 9
S_LAST_STIFFNESS = 10  # last valid command: stiffness [N·m/rad], torque [N·m],
S_LAST_TORQUE = 11  # equilibrium [rad], impedance mode (0/1)
S_LAST_EQUILIBRIUM = 12
S_LAST_IMPEDANCE = 13
S_RATE_POS_REF = 14  # last references after the speed saturation [rad/s]
S_RATE_PIVOT_REF = 15
S_W1_REF = 16
S_W2_REF = 17
S_FLAGS = 18  # last tick's FLAG_* bits
CONTROLLER_STATE = 19

# ---------------------------------------------------------------- status flag bits
FLAG_CURRENT_SATURATED = 1
FLAG_SPEED_SATURATED = 2
FLAG_ENVELOPE_CUT = 4
FLAG_REJECTED = 8
FLAG_RIGID = 16
FLAG_DEFLECTION_ACTIVE = 32

# ---------------------------------------------------------------- plant constants (P_*)
P_N1 = 0
P_N2 = 1
P_RHO = 2
P_R0 = 3
P_GAIN = 4
P_LT = 5
P_KS = 6
P_HR = 7
P_THETA_MECH = 8
P_M1_LIMIT = 9
P_M1_KT = 10
P_M1_VISCOUS = 11
P_M1_COULOMB = 12
P_M1_SPEED = 13
P_M2_LIMIT = 14
P_M2_KT = 15
P_M2_VISCOUS = 16
P_M2_COULOMB = 17
P_M2_SPEED = 18
P_DAMPING_TIME = 19
P_DEFLECTION_DAMPING = 20
P_STOP_STIFFNESS = 21
P_STOP_DAMPING = 22
P_PIVOT_VISCOUS = 23
P_PIVOT_FRICTION = 24
P_FRICTION_SPEED = 25
P_TRAVEL_STIFFNESS = 26
P_TRAVEL_DAMPING = 27
P_INV_PP = 28
P_INV_PV = 29
P_INV_VV = 30
P_LAW = 31
PLANT_CONSTANTS = 32


# ====================================================================== shared geometry
@njit(cache=True)
def lever_of(gear_radius: float, theta_pivot: float) -> float:
    """Pivot position ``l_s = R0 (1 - cos theta_pivot)`` [m], travel clamped to [0, pi]."""
    clamped = 0.0 if theta_pivot < 0.0 else (_PI if theta_pivot > _PI else theta_pivot)
    return gear_radius * (1.0 - math.cos(clamped))


@njit(cache=True)
def series_stiffness_at(lever_gain: float, stroke: float, ks: float, lever: float) -> float:
    """Stiffness law in series with the structure ``k_struct`` [N·m/rad] at a pivot [m]."""
    num = lever_gain * lever * lever
    gap = stroke - lever
    return num * ks / (num + ks * gap * gap)


@njit(cache=True)
def spring_travel(
    deflection_mech: float,
    spring_compression: float,
    output_radius: float,
    stroke: float,
    lever: float,
) -> float:
    """Largest spring deflection [rad] at a pivot [m]: the spring's travel or the stop."""
    if lever <= 0.0:
        return deflection_mech
    travel = spring_compression * (stroke - lever) / (output_radius * lever)
    return travel if travel < deflection_mech else deflection_mech


@njit(cache=True)
def pivot_angle_for(c, stiffness: float) -> float:  # noqa: ANN001
    """``theta_pivot,d`` [rad] for a stiffness [N·m/rad] (inverse law incl. the structure)."""
    ks = c[C_KS]
    if stiffness >= ks:
        return _PI
    law = stiffness * ks / (ks - stiffness)  # undo the series structure
    root = math.sqrt(law / c[C_LEVER_GAIN])
    lever = c[C_STROKE] * root / (1.0 + root)
    cosine = 1.0 - lever / c[C_GEAR_RADIUS]
    return math.acos(cosine if cosine > -1.0 else -1.0)


@njit(cache=True)
def pivot_target(c, stiffness: float, deflection: float) -> float:  # noqa: ANN001
    """``theta_pivot,d`` [rad] for a desired stiffness [N·m/rad] at the measured deflection
    [rad]. The DSO-VSA's stiffness does not depend on the deflection; the coupled law's local
    stiffness ``k(l_s) cos(2 phi)`` does, so its pivot must follow the deflection."""
    if c[C_LAW] == LAW_COUPLED:
        cosine = math.cos(2.0 * deflection)
        return pivot_angle_for(c, stiffness / (cosine if cosine > 0.1 else 0.1))
    return pivot_angle_for(c, stiffness)


@njit(cache=True)
def deflection_target(c, torque: float, stiffness: float) -> float:  # noqa: ANN001
    """``theta_tau,d`` [rad] delivering ``torque`` on the link [N·m] at the measured stiffness
    [N·m/rad]: ``-torque / delta`` (DSO-VSA, linear spring); the coupled law inverts
    ``torque = -k sin(2 phi) / 2``."""
    if c[C_LAW] == LAW_COUPLED:
        ratio = 2.0 * torque / stiffness
        ratio = -1.0 if ratio < -1.0 else (1.0 if ratio > 1.0 else ratio)
        return -0.5 * math.asin(ratio)
    return -torque / stiffness


@njit(cache=True)
def envelope_at(c, lever: float) -> float:  # noqa: ANN001
    """Torque the actuator can hold at a pivot [m] [N·m] (spring envelope, nominal cap)."""
    stroke, nominal = c[C_STROKE], c[C_NOMINAL_TORQUE]
    if lever >= stroke:
        return nominal
    spring = series_stiffness_at(c[C_LEVER_GAIN], stroke, c[C_KS], lever)
    travel = spring_travel(
        c[C_DEFLECTION_MECH], c[C_SPRING_COMPRESSION], c[C_OUTPUT_RADIUS], stroke, lever
    )
    envelope = spring * travel
    return nominal if nominal < envelope else envelope


# ====================================================================== cascade PI
@njit(cache=True)
def cascade_tick(  # noqa: ANN201
    c,  # noqa: ANN001
    s,  # noqa: ANN001
    stiffness: float,
    torque: float,
    equilibrium: float,
    impedance: bool,
    phi_1: float,
    phi_2: float,
    q_out: float,
    v_out: float,
):
    """One tick of the cascade PI (reference section 4; :mod:`exo_vsa.actuator.controller`).

    Args:
        c: Controller constants (``C_*`` layout).
        s: Controller state (``S_*`` layout), updated in place.
        stiffness: Desired stiffness [N·m/rad] (inf: rigid mode).
        torque: Torque on the link [N·m] (torque mode) or feed-forward at ``equilibrium``.
        equilibrium: Equilibrium angle [rad] (impedance mode).
        impedance: Impedance mode (render the spring about ``equilibrium``).
        phi_1, phi_2: Measured motor angles [rad].
        q_out, v_out: Measured output angle [rad] and rate [rad/s].

    Returns:
        ``(current_1, current_2, flags)`` [A, A, ``FLAG_*`` bits].
    """
    flags = 0
    if stiffness >= 0.0 and math.isfinite(torque) and math.isfinite(equilibrium):
        s[S_LAST_STIFFNESS], s[S_LAST_TORQUE] = stiffness, torque
        s[S_LAST_EQUILIBRIUM] = equilibrium
        s[S_LAST_IMPEDANCE] = 1.0 if impedance else 0.0
    else:
        flags |= FLAG_REJECTED
        stiffness, torque = s[S_LAST_STIFFNESS], s[S_LAST_TORQUE]
        equilibrium, impedance = s[S_LAST_EQUILIBRIUM], s[S_LAST_IMPEDANCE] != 0.0
    ratio_ring, ratio_sun = c[C_RATIO_RING], c[C_RATIO_SUN]
    gear_radius, stroke, ks = c[C_GEAR_RADIUS], c[C_STROKE], c[C_KS]
    dt, rho, alpha = c[C_DT], c[C_RHO], c[C_ALPHA]
    # measurements -> generalised coordinates and motor rates
    theta_ring = phi_1 / ratio_ring
    theta_sun = phi_2 / ratio_sun
    theta_pos = alpha * theta_ring + c[C_ONE_MINUS_ALPHA] * theta_sun
    theta_pivot = alpha * (theta_ring - theta_sun)
    if s[S_HAS_PREV] == 0.0:
        prev_1, prev_2 = phi_1, phi_2
    else:
        prev_1, prev_2 = s[S_PREV_PHI_1], s[S_PREV_PHI_2]
    blend = c[C_BLEND]
    omega_1 = s[S_OMEGA_1] + blend * ((phi_1 - prev_1) / dt - s[S_OMEGA_1])
    omega_2 = s[S_OMEGA_2] + blend * ((phi_2 - prev_2) / dt - s[S_OMEGA_2])
    s[S_OMEGA_1], s[S_OMEGA_2] = omega_1, omega_2
    s[S_PREV_PHI_1], s[S_PREV_PHI_2], s[S_HAS_PREV] = phi_1, phi_2, 1.0
    lever = lever_of(gear_radius, theta_pivot)
    delta_meas = series_stiffness_at(c[C_LEVER_GAIN], stroke, ks, lever)
    # 1. set points
    rigid = stiffness == _INF
    if not rigid and stiffness > ks:
        # a finite stiffness the lever cannot give (> k_struct): the rigid end is the closest;
        # brought inside and reported
        flags |= FLAG_ENVELOPE_CUT
    if rigid:
        flags |= FLAG_RIGID
        pivot_d = _PI
        envelope = c[C_NOMINAL_TORQUE]
    else:
        pivot_d = pivot_target(c, stiffness, q_out - theta_pos)
        envelope = envelope_at(c, gear_radius * (1.0 - math.cos(pivot_d)))
    torque, cut = _clamp(torque, envelope)
    if cut:
        flags |= FLAG_ENVELOPE_CUT
    # 2. outer loops
    error_pivot = pivot_d - theta_pivot
    rate_pivot_d = c[C_PIVOT_KP] * error_pivot + s[S_INT_PIVOT]
    unclamped = rate_pivot_d
    rate_limit = c[C_RATE_LIMIT]
    if rate_pivot_d > rate_limit:
        rate_pivot_d = rate_limit
    elif rate_pivot_d < -rate_limit:
        rate_pivot_d = -rate_limit
    # pivot acceleration limit: keeps both motors inside their current limits while the pivot
    # accelerates, so the position loop keeps authority (no theta_pos drift)
    previous, step = s[S_RATE_PIVOT_PREV], c[C_PIVOT_STEP]
    if rate_pivot_d > previous + step:
        rate_pivot_d = previous + step
    elif rate_pivot_d < previous - step:
        rate_pivot_d = previous - step
    pivot_clamped = rate_pivot_d != unclamped
    active = not rigid and delta_meas >= c[C_MIN_STIFFNESS]
    feedforward = 0.0 if impedance else v_out
    if rigid or delta_meas >= ks * 0.999:
        # rigid mode: position control of theta_pos through the structure
        pos_d = (equilibrium if impedance else q_out) + torque / ks
    elif not active:
        # no stiffness to act through: the deflection loop only keeps theta_tau = 0
        if torque != 0.0:
            flags |= FLAG_ENVELOPE_CUT
        pos_d = q_out if not impedance else equilibrium
    else:
        travel = spring_travel(
            c[C_DEFLECTION_MECH], c[C_SPRING_COMPRESSION], c[C_OUTPUT_RADIUS], stroke, lever
        )
        # the spring's travel bounds the deflection the set point may reach
        bound = c[C_ENVELOPE_MARGIN] * travel
        if impedance:
            pos_d = equilibrium + torque / delta_meas
            deflection_d, cut = _clamp(q_out - pos_d, bound)
            if cut:
                pos_d = q_out - deflection_d
                flags |= FLAG_ENVELOPE_CUT
        else:
            deflection_d, cut = _clamp(deflection_target(c, torque, delta_meas), bound)
            if cut:
                flags |= FLAG_ENVELOPE_CUT
            pos_d = q_out - deflection_d
    if active:
        flags |= FLAG_DEFLECTION_ACTIVE
    # PI_p on the deflection error written as the internal-gear error:
    # e_tau = theta_tau,d - theta_tau = -(theta_pos,d - theta_pos), and
    # thetadot_pos,d = thetadot_o - PI_p(e_tau) = thetadot_o + PI_p(theta_pos,d - theta_pos).
    error_pos = pos_d - theta_pos
    correction = c[C_DEFLECTION_KP] * error_pos + s[S_INT_POS]
    # braking-distance limit: the internal gear's reflected inertia (~0.7 kg·m^2) at the
    # motors' speed limit stores more energy than the spring holds, so the approach rate is
    # capped at sqrt(2 a |e|) to stop at the set point, not in the hard stop
    braking = math.sqrt(c[C_DECELERATION_2] * abs(error_pos))
    position_clamped = False
    if correction > braking:
        correction, position_clamped = braking, True
    elif correction < -braking:
        correction, position_clamped = -braking, True
    rate_pos_d = feedforward + correction
    # 3. allocation (inverse DTM kinematics) and speed saturation
    w1_d = ratio_ring * (rate_pos_d + rho * rate_pivot_d)
    w2_d = ratio_sun * (rate_pos_d - rate_pivot_d)
    scale_1, scale_2 = abs(w1_d) / c[C_WMAX_1], abs(w2_d) / c[C_WMAX_2]
    scale = scale_2 if scale_2 > scale_1 else scale_1
    if scale > 1.0:
        w1_d /= scale
        w2_d /= scale
        flags |= FLAG_SPEED_SATURATED
        rate_pos_d /= scale
        rate_pivot_d /= scale
    else:
        # outer integrators only while the rate references are not saturated (anti-windup)
        if pivot_d >= _PI or pivot_d <= 0.0:
            # at a travel end the stop holds the pivot: no integral action into it
            s[S_INT_PIVOT] = 0.0
        elif not pivot_clamped:
            s[S_INT_PIVOT] += c[C_PIVOT_KI] * error_pivot * dt
        if not position_clamped:
            s[S_INT_POS] += c[C_DEFLECTION_KI] * error_pos * dt
    s[S_RATE_PIVOT_PREV] = rate_pivot_d
    s[S_RATE_POS_REF], s[S_RATE_PIVOT_REF] = rate_pos_d, rate_pivot_d
    s[S_W1_REF], s[S_W2_REF] = w1_d, w2_d
    # 4. inner velocity loops, one per motor, with anti-windup
    ti = c[C_VELOCITY_TI]
    current_1, saturated_1 = _velocity_loop(
        s, S_INT_V_1, c[C_KV_1], c[C_IMAX_1], w1_d - omega_1, dt, ti
    )
    current_2, saturated_2 = _velocity_loop(
        s, S_INT_V_2, c[C_KV_2], c[C_IMAX_2], w2_d - omega_2, dt, ti
    )
    if saturated_1 or saturated_2:
        flags |= FLAG_CURRENT_SATURATED
    s[S_FLAGS] = flags
    return current_1, current_2, flags


@njit(cache=True)
def _clamp(value: float, bound: float):  # noqa: ANN202
    """``(value brought inside [-bound, bound], whether it was outside)``."""
    if value > bound:
        return bound, True
    if value < -bound:
        return -bound, True
    return value, False


@njit(cache=True)
def _velocity_loop(s, slot: int, kp: float, limit: float, error: float, dt: float, ti: float):  # noqa: ANN001, ANN202
    """Inner PI of one motor: ``(current [A], saturated)``; the integrator ``s[slot]`` [A]
    freezes while the output is saturated in the error's direction."""
    current = kp * error + s[slot]
    if current > limit:
        if error < 0.0:
            s[slot] += kp * error * dt / ti
        return limit, True
    if current < -limit:
        if error > 0.0:
            s[slot] += kp * error * dt / ti
        return -limit, True
    s[slot] += kp * error * dt / ti
    return current, False


# ====================================================================== plant
@njit(cache=True)
def contact_deflection(p, lever: float) -> float:  # noqa: ANN001
    """Deflection [rad] where the hard stop engages at a pivot [m]: the spring torque reaches
    ``delta * max_deflection`` (spring and structure in series)."""
    gap = p[P_LT] - lever
    if gap <= 0.0:
        return _INF
    theta_mech = p[P_THETA_MECH]
    if lever <= 0.0:
        return theta_mech
    bound = p[P_HR] * gap / lever
    if not bound < theta_mech:
        bound = theta_mech
    return bound * (1.0 + p[P_GAIN] * lever * lever / (gap * gap) / p[P_KS])


@njit(cache=True)
def spring(p, theta_pos: float, angle: float, rate_pos: float, q_out: float, v_out: float):  # noqa: ANN001, ANN201
    """The spring, its damping and the deflection hard stop.

    Args:
        p: Plant constants (``P_*`` layout).
        theta_pos, angle, rate_pos: Internal gear angle [rad], pivot angle [rad], internal
            gear rate [rad/s].
        q_out, v_out: Output link angle [rad] and rate [rad/s].

    Returns:
        ``(torque_on_link [N·m], force_on_theta_pivot [N·m], contact, stiffness [N·m/rad])``
        with ``stiffness`` the series stiffness at the pivot (hard stop excluded).
    """
    clamped = 0.0 if angle < 0.0 else (_PI if angle > _PI else angle)
    lever = p[P_R0] * (1.0 - math.cos(clamped))
    stiffness = series_stiffness_at(p[P_GAIN], p[P_LT], p[P_KS], lever)
    deflection = q_out - theta_pos
    rate = v_out - rate_pos
    damping_time, deflection_damping = p[P_DAMPING_TIME], p[P_DEFLECTION_DAMPING]
    pivot_force = 0.0
    if p[P_LAW] == LAW_COUPLED:
        sine = math.sin(deflection)
        elastic = stiffness * (sine * math.cos(deflection) + damping_time * rate)
        elastic += deflection_damping * rate
        # E = k(l_s) sin^2(phi) / 2 depends on the pivot: the load back-drives it, -dE/dtheta
        gain, ks = p[P_GAIN], p[P_KS]
        gap = p[P_LT] - lever
        num = gain * lever * lever
        den = num + ks * gap * gap
        dnum = 2.0 * gain * lever
        slope = ks * (dnum * den - num * (dnum - 2.0 * ks * gap)) / (den * den)
        pivot_force = -slope * 0.5 * sine * sine * p[P_R0] * math.sin(clamped)
    else:
        elastic = stiffness * (deflection + damping_time * rate) + deflection_damping * rate
    limit = contact_deflection(p, lever)
    contact = False
    if deflection > limit:
        elastic += p[P_STOP_STIFFNESS] * (deflection - limit) + p[P_STOP_DAMPING] * rate
        contact = True
    elif deflection < -limit:
        elastic += p[P_STOP_STIFFNESS] * (deflection + limit) + p[P_STOP_DAMPING] * rate
        contact = True
    return -elastic, pivot_force, contact, stiffness


@njit(cache=True)
def _motor_torque(p, first: int, current: float, omega: float) -> float:  # noqa: ANN001
    """Shaft torque of one motor [N·m]: the driver saturates the current [A] at the continuous
    current, minus viscous and (tanh-smoothed) Coulomb friction at rotor rate ``omega`` [rad/s].
    ``first`` is the motor's first constant (``P_M1_LIMIT`` or ``P_M2_LIMIT``: limit, kt,
    viscous, Coulomb, friction speed)."""
    current = _clamp(current, p[first])[0]
    return (
        p[first + 1] * current
        - p[first + 2] * omega
        - p[first + 3] * math.tanh(omega / p[first + 4])
    )


@njit(cache=True)
def plant_derivative(  # noqa: ANN201
    p,  # noqa: ANN001
    theta_pos: float,
    angle: float,
    rate_pos: float,
    rate_pivot: float,
    current_1: float,
    current_2: float,
    q_out: float,
    v_out: float,
):
    """Continuous-time derivative of one actuator (:mod:`exo_vsa.actuator.dynamics`).

    Args:
        p: Plant constants (``P_*`` layout).
        theta_pos, angle, rate_pos, rate_pivot: The state [rad, rad, rad/s, rad/s].
        current_1, current_2: Current commands [A] (the drivers saturate them).
        q_out, v_out: Output link angle [rad] and rate [rad/s].

    Returns:
        ``(acc_pos [rad/s^2], acc_pivot [rad/s^2], torque_on_link [N·m], contact,
        stiffness [N·m/rad], damping [N·m·s/rad])``: the last two are
        ``-d torque / d q_out`` and ``-d torque / d v_out`` (hard stop included if engaged).
    """
    rho, n1, n2 = p[P_RHO], p[P_N1], p[P_N2]
    omega_1 = n1 * (rate_pos + rho * rate_pivot)
    omega_2 = n2 * (rate_pos - rate_pivot)
    tau_ring = n1 * _motor_torque(p, P_M1_LIMIT, current_1, omega_1)
    tau_sun = n2 * _motor_torque(p, P_M2_LIMIT, current_2, omega_2)
    torque_link, pivot_force, contact, stiffness = spring(
        p, theta_pos, angle, rate_pos, q_out, v_out
    )
    q_pivot = rho * tau_ring - tau_sun + pivot_force
    q_pos = tau_ring + tau_sun - torque_link
    q_pivot = (
        q_pivot
        - p[P_PIVOT_VISCOUS] * rate_pivot
        - p[P_PIVOT_FRICTION] * math.tanh(rate_pivot / p[P_FRICTION_SPEED])
    )
    if angle < 0.0:
        q_pivot -= p[P_TRAVEL_STIFFNESS] * angle + p[P_TRAVEL_DAMPING] * rate_pivot
    elif angle > _PI:
        q_pivot -= p[P_TRAVEL_STIFFNESS] * (angle - _PI) + p[P_TRAVEL_DAMPING] * rate_pivot
    inv_pv = p[P_INV_PV]
    damping = p[P_DEFLECTION_DAMPING] + p[P_DAMPING_TIME] * stiffness
    if contact:
        stiffness += p[P_STOP_STIFFNESS]
        damping += p[P_STOP_DAMPING]
    return (
        p[P_INV_PP] * q_pos + inv_pv * q_pivot,
        inv_pv * q_pos + p[P_INV_VV] * q_pivot,
        torque_link,
        contact,
        stiffness,
        damping,
    )
