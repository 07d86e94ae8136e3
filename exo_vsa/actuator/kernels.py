"""Compiled per-tick kernels of the DSO-VSA: the cascade PI tick and the plant derivative.

These are the only implementation of the per-tick physics and control: :class:`CascadePI` and
:class:`DSOVSA` call them one actuator at a time, and the simulator's bank kernel
(:mod:`exo_vsa.sim.kernel`) calls the same functions for every joint in one compiled loop.
They are plain float arithmetic compiled by numba (no fast-math; ``NUMBA_DISABLE_JIT=1`` runs
them as Python). Why numba: at four joints and 1 kHz the interpreter's per-operation cost, not
the arithmetic, was 60 % of a tick (``bench/tick.py``).

Data: ``a`` is an :data:`~exo_vsa.actuator.records.ACTUATOR` record (constants, by name),
``s`` a :data:`~exo_vsa.actuator.records.CONTROLLER_STATE` record (updated in place); the static
laws (pivot, stiffness, travel, envelope) are :mod:`exo_vsa.actuator.laws`. ``a.law`` selects
the spring law: ``LAW_DSO`` (stiffness independent of the deflection) or ``LAW_COUPLED`` (the
coupled baseline of :mod:`exo_vsa.actuator.coupled`).
"""

from __future__ import annotations

import math

from exo_vsa._numba import njit
from exo_vsa.actuator import laws
from exo_vsa.actuator.records import LAW_COUPLED, LAW_DSO

_PI = math.pi
_INF = math.inf

# ---------------------------------------------------------------- status flag bits
FLAG_CURRENT_SATURATED = 1
FLAG_SPEED_SATURATED = 2
FLAG_ENVELOPE_CUT = 4
FLAG_REJECTED = 8
FLAG_RIGID = 16
FLAG_DEFLECTION_ACTIVE = 32
FLAG_SENSOR_FAULT = 64

#: Largest plausible measurement magnitude [rad, rad/s]: a motor rotor turns at most ~1e3
#: rad/s and the run lasts hours at most, so anything beyond 1e7 is a fault (1e308 included).
MEASUREMENT_BOUND = 1e7


# ====================================================================== set points
@njit(cache=True)
def pivot_target(a, stiffness: float, deflection: float) -> float:  # noqa: ANN001
    """``theta_pivot,d`` [rad] for a desired stiffness [N·m/rad] (in series with the
    structure) at the measured deflection [rad]. The DSO-VSA's stiffness does not depend on the
    deflection; the coupled law's local stiffness ``k(l_s) cos(2 phi)`` does, so its pivot must
    follow the deflection."""
    if a.law == LAW_COUPLED:
        cosine = math.cos(2.0 * deflection)
        stiffness = stiffness / (cosine if cosine > 0.1 else 0.1)
    law = laws.law_for_series(a, stiffness)
    return laws.angle_of_pivot(a, laws.pivot_for_stiffness(a, law))


@njit(cache=True)
def deflection_target(a, torque: float, stiffness: float) -> float:  # noqa: ANN001
    """``theta_tau,d`` [rad] delivering ``torque`` on the link [N·m] at the measured stiffness
    [N·m/rad]: ``-torque / delta`` (DSO-VSA, linear spring); the coupled law inverts
    ``torque = -k sin(2 phi) / 2``."""
    if a.law == LAW_COUPLED:
        ratio = 2.0 * torque / stiffness
        ratio = -1.0 if ratio < -1.0 else (1.0 if ratio > 1.0 else ratio)
        return -0.5 * math.asin(ratio)
    return -torque / stiffness


# ====================================================================== cascade PI
@njit(cache=True)
def cascade_tick(  # noqa: ANN201
    a,  # noqa: ANN001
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
    """One tick of the cascade PI (reference section 4; :mod:`exo_vsa.actuator.controller`):
    command check, measurements, set points, outer loops, allocation, inner loops.

    Args:
        a: Actuator constants (:data:`~exo_vsa.actuator.records.ACTUATOR`).
        s: Controller state (:data:`~exo_vsa.actuator.records.CONTROLLER_STATE`), updated.
        stiffness: Desired stiffness [N·m/rad] (inf: rigid mode).
        torque: Torque on the link [N·m] (torque mode) or feed-forward at ``equilibrium``.
        equilibrium: Equilibrium angle [rad] (impedance mode).
        impedance: Impedance mode (render the spring about ``equilibrium``).
        phi_1, phi_2: Measured motor angles [rad].
        q_out, v_out: Measured output angle [rad] and rate [rad/s].

    Returns:
        ``(current_1, current_2, flags)`` [A, A, ``FLAG_*`` bits].
    """
    stiffness, torque, equilibrium, impedance, flags = _accept(
        s, stiffness, torque, equilibrium, impedance
    )
    if not _plausible(phi_1, phi_2, q_out, v_out):
        # a NaN, inf or absurd reading: no integrator, estimate or reference may absorb it;
        # the motors are unpowered this tick (the physical spring alone acts) and it is flagged
        s.status_flags = flags | FLAG_SENSOR_FAULT
        return 0.0, 0.0, s.status_flags
    # measurements -> generalised coordinates (DTM kinematics) and filtered motor rates
    theta_ring = phi_1 / a.ratio_ring
    theta_sun = phi_2 / a.ratio_sun
    theta_pos = a.alpha * theta_ring + (1.0 - a.alpha) * theta_sun
    theta_pivot = a.alpha * (theta_ring - theta_sun)
    _estimate_rates(a, s, phi_1, phi_2)
    lever = laws.pivot_of_angle(a, theta_pivot)
    delta_meas = laws.series_stiffness(a, lever)
    pivot_d, torque, flags = _set_points(a, stiffness, torque, q_out - theta_pos, flags)
    rate_pivot_d, pivot_clamped = _pivot_loop(a, s, pivot_d, theta_pivot)
    rigid = stiffness == _INF
    pos_d, flags = _position_set_point(
        a, rigid, impedance, torque, equilibrium, q_out, lever, delta_meas, flags
    )
    # PI_p on the deflection error written as the internal-gear error:
    # e_tau = theta_tau,d - theta_tau = -(theta_pos,d - theta_pos), and
    # thetadot_pos,d = thetadot_o - PI_p(e_tau) = thetadot_o + PI_p(theta_pos,d - theta_pos).
    error_pos = pos_d - theta_pos
    correction = a.deflection_kp * error_pos + s.int_pos
    # braking-distance limit: the internal gear's reflected inertia (~0.7 kg·m^2) at the
    # motors' speed limit stores more energy than the spring holds, so the approach rate is
    # capped at sqrt(2 a |e|) to stop at the set point, not in the hard stop
    braking = math.sqrt(a.braking * abs(error_pos))
    correction, position_clamped = _clamp(correction, braking)
    rate_pos_d = (0.0 if impedance else v_out) + correction
    saturated = _allocate_rates(a, s, rate_pos_d, rate_pivot_d)
    if saturated:
        flags |= FLAG_SPEED_SATURATED
    else:
        # outer integrators only while the rate references are not saturated (anti-windup)
        if pivot_d >= _PI or pivot_d <= 0.0:
            # at a travel end the stop holds the pivot: no integral action into it
            s.int_pivot = 0.0
        elif not pivot_clamped:
            s.int_pivot += a.pivot_ki * (pivot_d - theta_pivot) * a.dt
        if not position_clamped:
            s.int_pos += a.deflection_ki * error_pos * a.dt
    s.rate_pivot_prev = s.rate_pivot_ref
    low_1, high_1 = laws.current_window(
        a.m1_current_limit, a.m1_voltage, a.m1_resistance, a.m1_torque_constant, s.omega_1
    )
    low_2, high_2 = laws.current_window(
        a.m2_current_limit, a.m2_voltage, a.m2_resistance, a.m2_torque_constant, s.omega_2
    )
    current_1, saturated_1, s.int_v_1 = _velocity_loop(
        s.int_v_1, a.kv_1, low_1, high_1, s.w1_ref - s.omega_1, a.dt, a.velocity_ti
    )
    current_2, saturated_2, s.int_v_2 = _velocity_loop(
        s.int_v_2, a.kv_2, low_2, high_2, s.w2_ref - s.omega_2, a.dt, a.velocity_ti
    )
    if saturated_1 or saturated_2:
        flags |= FLAG_CURRENT_SATURATED
    s.status_flags = flags
    return current_1, current_2, flags


@njit(cache=True)
def _accept(s, stiffness: float, torque: float, equilibrium: float, impedance: bool):  # noqa: ANN001, ANN202
    """The command to render and the flags so far: a valid command is stored as the last one;
    an invalid one (NaN, negative stiffness, non-finite torque or equilibrium) is replaced by
    the last valid command and flagged ``FLAG_REJECTED``."""
    if stiffness >= 0.0 and math.isfinite(torque) and math.isfinite(equilibrium):
        s.last_stiffness, s.last_torque = stiffness, torque
        s.last_equilibrium = equilibrium
        s.last_impedance = 1.0 if impedance else 0.0
        return stiffness, torque, equilibrium, impedance, 0
    return (
        s.last_stiffness,
        s.last_torque,
        s.last_equilibrium,
        s.last_impedance != 0.0,
        FLAG_REJECTED,
    )


@njit(cache=True)
def _plausible(phi_1: float, phi_2: float, q_out: float, v_out: float) -> bool:
    """Whether every measurement is finite and within :data:`MEASUREMENT_BOUND`."""
    bound = MEASUREMENT_BOUND
    return abs(phi_1) < bound and abs(phi_2) < bound and abs(q_out) < bound and abs(v_out) < bound


@njit(cache=True)
def _estimate_rates(a, s, phi_1: float, phi_2: float) -> None:  # noqa: ANN001
    """Motor rates [rad/s] from encoder differences, first-order filtered (``rate_blend``)."""
    if s.has_prev == 0.0:
        prev_1, prev_2 = phi_1, phi_2
    else:
        prev_1, prev_2 = s.prev_phi_1, s.prev_phi_2
    blend = a.rate_blend
    s.omega_1 += blend * ((phi_1 - prev_1) / a.dt - s.omega_1)
    s.omega_2 += blend * ((phi_2 - prev_2) / a.dt - s.omega_2)
    s.prev_phi_1, s.prev_phi_2, s.has_prev = phi_1, phi_2, 1.0


@njit(cache=True)
def _set_points(a, stiffness: float, torque: float, deflection: float, flags: int):  # noqa: ANN001, ANN202
    """``(theta_pivot,d [rad], torque brought inside the envelope [N·m], flags)``: the pivot
    for the commanded stiffness, and the torque limited to the envelope at that stiffness
    (:func:`laws.torque_envelope`, the same law as :func:`exo_vsa.actuator.vsm.max_torque`)."""
    if stiffness == _INF:
        flags |= FLAG_RIGID
        pivot_d = _PI
        envelope = a.nominal_torque
    else:
        if stiffness > a.structural_stiffness:
            # a finite stiffness the lever cannot give (> k_struct): the rigid end is the
            # closest; brought inside and reported
            flags |= FLAG_ENVELOPE_CUT
        pivot_d = pivot_target(a, stiffness, deflection)
        envelope = laws.torque_envelope(a, stiffness)
    torque, cut = _clamp(torque, envelope)
    if cut:
        flags |= FLAG_ENVELOPE_CUT
    return pivot_d, torque, flags


@njit(cache=True)
def _pivot_loop(a, s, pivot_d: float, theta_pivot: float):  # noqa: ANN001, ANN202
    """Pivot PI with reference-rate feed-forward, a limit on the feedback's rate and a slew
    limit: ``(thetadot_pivot,d [rad/s], feedback clamped)``.

    ``thetadot_pivot,d = w_ff d(theta_pivot,d)/dt + clamp(kp e + ki int e, min(pivot_rate_limit,
    sqrt(2 a_pivot |e|)))`` (``w_ff`` = ``pivot_feedforward``, ``a_pivot`` the
    ``pivot_acceleration``). The set point's rate is its difference over one tick, bounded by
    the pivot rate the motors' speed limits allow and low-pass filtered
    (``feedforward_blend``): a command that jitters from tick to tick (an allocator solving on
    quantised measurements) or moves in steps (an allocator at 100 Hz) is not differentiated
    raw, and a ramp's rate still comes through exactly once the filter has settled. The
    feed-forward carries a moving reference (the 0.5 Hz stroke sine moves the pivot gear at
    pi rad/s) and the feedback's own limit sets the step response (the 0 -> 60 mm step's 90 %
    rise time, Table I's 0.82 s); the allocation still scales both motors into their speed
    limits. The slew (pivot acceleration) limit keeps both motors inside their current limits
    while the pivot accelerates, so the position loop keeps authority (no theta_pos drift)."""
    if s.has_pivot_set != 0.0:
        difference = (pivot_d - s.pivot_set_prev) / a.dt
        top_1 = a.max_speed_1 / abs(a.ratio_ring * a.rho)
        top_2 = a.max_speed_2 / abs(a.ratio_sun)
        difference, _ = _clamp(difference, top_1 if top_1 < top_2 else top_2)
        s.pivot_set_rate += a.feedforward_blend * (difference - s.pivot_set_rate)
    s.pivot_set_prev, s.has_pivot_set = pivot_d, 1.0
    feedforward = s.pivot_set_rate
    error = pivot_d - theta_pivot
    unclamped = a.pivot_kp * error + s.int_pivot
    # braking-distance limit (as the position loop's): the feedback's approach rate is capped
    # at sqrt(2 a |e|) so the pivot can stop at its set point (or a travel end) at the
    # acceleration the slew limit allows, instead of in the travel stop
    braking = math.sqrt(a.pivot_braking * abs(error))
    limit = a.pivot_rate_limit if a.pivot_rate_limit < braking else braking
    feedback, clamped = _clamp(unclamped, limit)
    rate = a.pivot_feedforward * feedforward + feedback
    previous, slew = s.rate_pivot_prev, a.pivot_slew
    if rate > previous + slew:
        rate, clamped = previous + slew, True
    elif rate < previous - slew:
        rate, clamped = previous - slew, True
    return rate, clamped


@njit(cache=True)
def _position_set_point(  # noqa: ANN202
    a,  # noqa: ANN001
    rigid: bool,
    impedance: bool,
    torque: float,
    equilibrium: float,
    q_out: float,
    lever: float,
    delta_meas: float,
    flags: int,
):
    """``(theta_pos,d [rad], flags)``: the internal-gear set point delivering ``torque`` [N·m]
    through the measured stiffness ``delta_meas`` [N·m/rad] at pivot ``lever`` [m], the
    backlash's dead zone compensated (:func:`_backlash_offset`)."""
    active = not rigid and delta_meas >= a.min_stiffness
    if active:
        flags |= FLAG_DEFLECTION_ACTIVE
    if rigid or delta_meas >= a.structural_stiffness * 0.999:
        # rigid mode: position control of theta_pos through the structure
        base = equilibrium if impedance else q_out
        pos_d = base + torque / a.structural_stiffness
        return pos_d - _backlash_offset(a, q_out - pos_d), flags
    if not active:
        # no stiffness to act through: the deflection loop only keeps theta_tau = 0
        if torque != 0.0:
            flags |= FLAG_ENVELOPE_CUT
        return (equilibrium if impedance else q_out), flags
    # the spring's travel bounds the deflection the set point may reach
    bound = a.envelope_margin * laws.spring_travel(a, lever)
    if impedance:
        pos_d = equilibrium + torque / delta_meas
        deflection_d, cut = _clamp(q_out - pos_d, bound)
        if cut:
            pos_d = q_out - deflection_d
    else:
        deflection_d, cut = _clamp(deflection_target(a, torque, delta_meas), bound)
        pos_d = q_out - deflection_d
    if cut:
        flags |= FLAG_ENVELOPE_CUT
    return pos_d - _backlash_offset(a, q_out - pos_d), flags


@njit(cache=True)
def _backlash_offset(a, deflection: float) -> float:  # noqa: ANN001
    """Backlash inverse [rad]: the extra deflection that takes the dead zone
    (:func:`laws.dead_zone`) out of a deflection set point [rad], ``w b/2 tanh(d / (b/2))``
    (``w`` = ``backlash_compensation``; smoothed through zero so a zero-torque set point does
    not chatter across the clearance; exact to 1 % beyond 2.6 half-clearances)."""
    half = a.backlash_half
    if half == 0.0 or a.backlash_compensation == 0.0:
        return 0.0
    return a.backlash_compensation * half * math.tanh(deflection / half)


@njit(cache=True)
def _allocate_rates(a, s, rate_pos: float, rate_pivot: float) -> bool:  # noqa: ANN001
    """Inverse DTM kinematics to the motor rate references, scaled by one common factor if
    either exceeds its speed limit (keeps the direction); writes the references into ``s``
    [rad/s] and returns whether they were scaled."""
    w1 = a.ratio_ring * (rate_pos + a.rho * rate_pivot)
    w2 = a.ratio_sun * (rate_pos - rate_pivot)
    scale_1, scale_2 = abs(w1) / a.max_speed_1, abs(w2) / a.max_speed_2
    scale = scale_2 if scale_2 > scale_1 else scale_1
    saturated = scale > 1.0
    if saturated:
        w1, w2 = w1 / scale, w2 / scale
        rate_pos, rate_pivot = rate_pos / scale, rate_pivot / scale
    s.rate_pos_ref, s.rate_pivot_ref = rate_pos, rate_pivot
    s.w1_ref, s.w2_ref = w1, w2
    return saturated


@njit(cache=True)
def _clamp(value: float, bound: float):  # noqa: ANN202
    """``(value brought inside [-bound, bound], whether it was outside)``."""
    if value > bound:
        return bound, True
    if value < -bound:
        return -bound, True
    return value, False


@njit(cache=True)
def _velocity_loop(  # noqa: ANN202
    integral: float, kp: float, low: float, high: float, error: float, dt: float, ti: float
):
    """Inner PI of one motor: ``(current [A], saturated, new integral [A])`` with the current
    inside the driver's window ``[low, high]`` [A] (continuous current and voltage against the
    estimated back-EMF, :func:`laws.current_window`); the integrator freezes while the output is
    saturated in the error's direction."""
    current = kp * error + integral
    step = kp * error * dt / ti
    if current > high:
        return high, True, (integral + step if error < 0.0 else integral)
    if current < low:
        return low, True, (integral + step if error > 0.0 else integral)
    return current, False, integral + step


# ====================================================================== plant
@njit(cache=True)
def contact_deflection(a, lever: float) -> float:  # noqa: ANN001
    """Deflection [rad] where the hard stop engages at a pivot [m]: the spring torque reaches
    ``delta * max_deflection`` (spring and structure in series)."""
    if lever >= a.stroke:
        return _INF
    return laws.spring_travel(a, lever) * (1.0 + laws.stiffness(a, lever) / a.structural_stiffness)


@njit(cache=True)
def contact_deflections(actuators, pivot, out) -> None:  # noqa: ANN001
    """:func:`contact_deflection` [rad] of every sample (N, n) of pivots [m] (N, n), column
    ``i`` with actuator record ``actuators[i]``; pivots clamped to [0, stroke] first."""
    for i in range(pivot.shape[1]):
        a = actuators[i]
        for k in range(pivot.shape[0]):
            lever = min(max(pivot[k, i], 0.0), a.stroke)
            out[k, i] = contact_deflection(a, lever)


@njit(cache=True)
def spring(a, theta_pos: float, angle: float, rate_pos: float, q_out: float, v_out: float):  # noqa: ANN001, ANN201
    """The spring, its damping, the backlash and the deflection hard stop.

    The spring acts on the dead-zoned deflection ``dz(q_out - theta_pos)`` (backlash,
    :func:`laws.dead_zone`): DSO-VSA ``k dz`` (reference section 3), HVSA
    ``k sin(dz) cos(dz)`` (:mod:`exo_vsa.actuator.coupled`). Its energy
    ``E = k(l_s) g(dz) / 2`` (``g = dz^2``, resp. ``sin^2 dz``) back-drives the pivot with
    ``-dE/dtheta_pivot`` (:func:`laws.pivot_force`).

    Args:
        a: Actuator constants (:data:`~exo_vsa.actuator.records.ACTUATOR`).
        theta_pos, angle, rate_pos: Internal gear angle [rad], pivot angle [rad], internal
            gear rate [rad/s].
        q_out, v_out: Output link angle [rad] and rate [rad/s].

    Returns:
        ``(torque_on_link [N·m], force_on_theta_pivot [N·m], contact, stiffness [N·m/rad])``
        with ``stiffness`` the series stiffness at the pivot (hard stop excluded; the dead
        zone's zero slope inside the clearance is not reported: an implicit solve uses the
        engaged stiffness, an upper bound).
    """
    lever = laws.pivot_of_angle(a, angle)
    stiffness = laws.series_stiffness(a, lever)
    deflection = q_out - theta_pos
    engaged = laws.dead_zone(deflection, a.backlash_half)
    rate = v_out - rate_pos
    if a.law == LAW_COUPLED:
        sine = math.sin(engaged)
        elastic = stiffness * (sine * math.cos(engaged) + a.damping_time * rate)
        shape = sine * sine
    else:
        elastic = stiffness * (engaged + a.damping_time * rate)
        shape = engaged * engaged
    pivot_force = laws.pivot_force(a, angle, shape) if stiffness != _INF else 0.0
    elastic += a.deflection_damping * rate
    limit = contact_deflection(a, lever)
    contact = False
    if deflection > limit:
        elastic += a.stop_stiffness * (deflection - limit) + a.stop_damping * rate
        contact = True
    elif deflection < -limit:
        elastic += a.stop_stiffness * (deflection + limit) + a.stop_damping * rate
        contact = True
    return -elastic, pivot_force, contact, stiffness


@njit(cache=True)
def _motor_torque(  # noqa: ANN202
    current: float,
    omega: float,
    limit: float,
    torque_constant: float,
    voltage: float,
    resistance: float,
    viscous: float,
    coulomb: float,
    friction_speed: float,
    efficiency: float,
):
    """Torque one motor passes into its gear train [N·m, motor side]: the driver saturates the
    current [A] to :func:`laws.current_window` at rotor rate ``omega`` [rad/s]; minus viscous
    and (tanh-smoothed) Coulomb friction, minus the train's load-dependent loss
    ``(1 - efficiency) |k_t i| tanh(omega / friction_speed)`` (``efficiency`` of the power
    passes while driving, :class:`~exo_vsa.actuator.dynamics.DynamicsParams`)."""
    low, high = laws.current_window(limit, voltage, resistance, torque_constant, omega)
    current = low if current < low else (high if current > high else current)
    drive = torque_constant * current
    smooth = math.tanh(omega / friction_speed)
    loss = (1.0 - efficiency) * abs(drive) * smooth
    return drive - viscous * omega - coulomb * smooth - loss


@njit(cache=True)
def _gear_friction(viscous: float, coulomb: float, rate: float, friction_speed: float) -> float:
    """Friction [N·m] of a gear turning at ``rate`` [rad/s]: viscous + tanh-smoothed
    Coulomb."""
    return viscous * rate + coulomb * math.tanh(rate / friction_speed)


@njit(cache=True)
def plant_derivative(  # noqa: ANN201
    a,  # noqa: ANN001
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
        a: Actuator constants (:data:`~exo_vsa.actuator.records.ACTUATOR`).
        theta_pos, angle, rate_pos, rate_pivot: The state [rad, rad, rad/s, rad/s].
        current_1, current_2: Current commands [A] (the drivers saturate them).
        q_out, v_out: Output link angle [rad] and rate [rad/s].

    Returns:
        ``(acc_pos [rad/s^2], acc_pivot [rad/s^2], torque_on_link [N·m], contact,
        stiffness [N·m/rad], damping [N·m·s/rad])``: the last two are
        ``-d torque / d q_out`` and ``-d torque / d v_out`` (hard stop included if engaged).
    """
    rate_ring = rate_pos + a.rho * rate_pivot
    rate_sun = rate_pos - rate_pivot
    omega_1 = a.ratio_ring * rate_ring
    omega_2 = a.ratio_sun * rate_sun
    tau_ring = a.ratio_ring * _motor_torque(
        current_1,
        omega_1,
        a.m1_current_limit,
        a.m1_torque_constant,
        a.m1_voltage,
        a.m1_resistance,
        a.m1_viscous,
        a.m1_coulomb,
        a.m1_friction_speed,
        a.gear_efficiency,
    )
    tau_ring -= _gear_friction(a.ring_viscous, a.ring_coulomb, rate_ring, a.friction_speed)
    tau_sun = a.ratio_sun * _motor_torque(
        current_2,
        omega_2,
        a.m2_current_limit,
        a.m2_torque_constant,
        a.m2_voltage,
        a.m2_resistance,
        a.m2_viscous,
        a.m2_coulomb,
        a.m2_friction_speed,
        a.gear_efficiency,
    )
    tau_sun -= _gear_friction(a.sun_viscous, a.sun_coulomb, rate_sun, a.friction_speed)
    torque_link, pivot_force, contact, stiffness = spring(
        a, theta_pos, angle, rate_pos, q_out, v_out
    )
    q_pos = tau_ring + tau_sun - torque_link
    q_pivot = a.rho * tau_ring - tau_sun + pivot_force
    q_pivot -= a.pivot_viscous * rate_pivot
    q_pivot -= a.pivot_friction * math.tanh(rate_pivot / a.friction_speed)
    if angle < 0.0:
        q_pivot -= a.travel_stiffness * angle + a.travel_damping * rate_pivot
    elif angle > _PI:
        q_pivot -= a.travel_stiffness * (angle - _PI) + a.travel_damping * rate_pivot
    stiffness_total, damping = spring_gradient(a, stiffness, contact)
    return (
        a.inv_pp * q_pos + a.inv_pv * q_pivot,
        a.inv_pv * q_pos + a.inv_vv * q_pivot,
        torque_link,
        contact,
        stiffness_total,
        damping,
    )


@njit(cache=True)
def holding_state(a, torque: float, q_out: float, angle: float):  # noqa: ANN001, ANN201
    """The static equilibrium holding ``torque`` on the link [N·m] at rest, with the link at
    ``q_out`` [rad] and the pivot gear at ``angle`` [rad]: ``(theta_pos [rad], current_1 [A],
    current_2 [A])``.

    The deflection inverts the spring law through the backlash (dead zone plus half the
    clearance); the drive torques solve the carrier and pivot statics of
    :func:`plant_derivative` at rest (no friction, no efficiency loss):
    ``tau_r + tau_s = torque`` and ``(r/R) tau_r - tau_s = -Q_spring`` (the pivot's holding
    torque against the back-drive), i.e. ``tau_r = (torque - Q_spring) / (1 + r/R)`` (2:1 when
    the pivot is not loaded). Below ``min_stiffness`` no torque can be held: the link's own
    angle and zero currents.
    """
    lever = laws.pivot_of_angle(a, angle)
    stiffness = laws.series_stiffness(a, lever)
    if stiffness < a.min_stiffness:
        return q_out, 0.0, 0.0
    engaged = deflection_target(a, torque, stiffness)
    deflection = engaged
    if engaged > 0.0:
        deflection += a.backlash_half
    elif engaged < 0.0:
        deflection -= a.backlash_half
    sine = math.sin(engaged)
    shape = sine * sine if a.law == LAW_COUPLED else engaged * engaged
    force = laws.pivot_force(a, angle, shape) if stiffness != _INF else 0.0
    tau_ring = (torque - force) / (1.0 + a.rho)
    tau_sun = torque - tau_ring
    current_1 = tau_ring / (a.ratio_ring * a.m1_torque_constant)
    current_2 = tau_sun / (a.ratio_sun * a.m2_torque_constant)
    return q_out - deflection, current_1, current_2


@njit(cache=True)
def spring_gradient(a, stiffness: float, contact: bool):  # noqa: ANN001, ANN201
    """``(-d tau_link / d q_out [N·m/rad], -d tau_link / d v_out [N·m·s/rad])`` from the series
    stiffness and the contact flag of :func:`spring` (hard stop included if engaged)."""
    damping = a.deflection_damping + a.damping_time * stiffness
    if contact:
        return stiffness + a.stop_stiffness, damping + a.stop_damping
    return stiffness, damping


#: ``(value brought inside [-bound, bound], whether it was outside)`` (compiled; the
#: simulator's bank uses it too).
clamp = _clamp

__all__ = [
    "FLAG_CURRENT_SATURATED",
    "FLAG_DEFLECTION_ACTIVE",
    "FLAG_ENVELOPE_CUT",
    "FLAG_REJECTED",
    "FLAG_RIGID",
    "FLAG_SENSOR_FAULT",
    "FLAG_SPEED_SATURATED",
    "LAW_COUPLED",
    "LAW_DSO",
    "cascade_tick",
    "clamp",
    "contact_deflection",
    "contact_deflections",
    "deflection_target",
    "holding_state",
    "pivot_target",
    "plant_derivative",
    "spring",
    "spring_gradient",
]
