"""The simulator's compiled per-tick work: every joint's sensors, cascade PI and actuator in
one loop, the implicit spring solve and the actuator update (numba, no fast-math).

:class:`~exo_vsa.sim.simulator.Simulator` calls three kernels per tick around Pinocchio:
:func:`control` -> ``aba`` + ``computeMinverse`` -> :func:`spring_solve` -> ``aba`` (midpoint)
-> :func:`advance`. They call the actuator kernels (:mod:`exo_vsa.actuator.kernels`) that
:class:`~exo_vsa.actuator.CascadePI` and :class:`~exo_vsa.actuator.DSOVSA` call, so the
simulator and the single-actuator classes run the same code. The equations are the simulator
module's docstring.

Data (records, fields by name; SI units): the bank's ``actuators`` / ``controllers`` /
``plants`` (:mod:`exo_vsa.actuator.records`), the per-joint :data:`JOINT` records, the run's
:data:`SETTINGS` record, the model's :func:`links_dtype` workspace and this tick's log row
(:mod:`exo_vsa.sim.recorder`).
"""

from __future__ import annotations

import math

import numpy as np

from exo_vsa._numba import njit, record_dtype
from exo_vsa.actuator import kernels as kn
from exo_vsa.actuator import laws

_F = "f8"

#: Per actuated joint: indices, sensors, stops, the held allocation and this tick's terms.
JOINT = record_dtype(
    [
        ("q_index", "i8"),  # index into q
        ("v_index", "i8"),  # index into v
        ("patient_index", "i8"),  # index into v the patient's torque acts on (the arm's joint)
        ("encoder_resolution", _F),  # motor encoders [rad/pulse] (0: ideal)
        ("lower", _F),  # range-of-motion stops [rad]
        ("upper", _F),
        ("stiffness", _F),  # allocated stiffness, held between solves [N·m/rad]
        ("torque_limit", _F),  # feed-forward bound, held between solves [N·m]
        ("current_1", _F),  # current commands, held between control ticks [A]
        ("current_2", _F),
        ("e_pos", _F),  # internal-gear acceleration without the spring [rad/s^2]
        ("e_pivot", _F),  # pivot acceleration without the spring [rad/s^2]
        ("damping", _F),  # h k / 2 + c of the linearised spring [N·m·s/rad]
        ("rhs", _F),  # right-hand side of the spring solve [N·m]
        ("spring", _F),  # the spring torque over the step, at the midpoint [N·m]
        ("torque", _F),  # explicit spring torque at t (on the link) [N·m]
        # fault injection (exo_vsa.safety.faults; all zero: no fault)
        ("fault_sensor", "i8"),  # 0 none, 1 output encoder, 2 motor encoder 1, 3 motor encoder 2
        ("fault_mode", "i8"),  # 1 reads fault_value (NaN: stuck at the first faulty read), 2 adds
        # uniform noise of amplitude fault_value [rad], 3 reads NaN
        ("fault_value", _F),  # [rad]
        ("fault_seed", "i8"),  # the noise's generator state (31-bit LCG)
        ("current_loss_1", _F),  # fraction of M1's commanded current the driver loses [-]
        ("current_loss_2", _F),  # (1: power lost)
        ("current_cap", _F),  # driver current limit cut to this [A] (0: none)
        # what the controller measured on the last control tick (the supervisor reads them)
        ("measured_q", _F),  # output angle [rad] as read (after any fault)
        ("measured_pos", _F),  # theta_pos from the motor encoders [rad]
        ("measured_pivot", _F),  # pivot from the motor encoders [m]
        ("commanded_1", _F),  # the cascade PI's current commands, before the driver [A]
        ("commanded_2", _F),
        # safety supervisor override (exo_vsa.safety.supervisor; 0: none)
        ("substitute_output", "i8"),  # 1: the output encoder is replaced by theta_pos - tau/k
        ("torque_mode", "i8"),  # 1: the cascade PI renders tau_ff alone (follows the link)
        ("hold_currents", "i8"),  # 1: the drivers get held_current_* instead of the PI's
        ("held_current_1", _F),  # [A]
        ("held_current_2", _F),
    ]
)

#: The run's constants (:class:`~exo_vsa.sim.simulator.SimSettings`).
SETTINGS = record_dtype(
    [
        ("dt", _F),  # integration step [s]
        ("output_resolution", _F),  # output encoder [rad/pulse]
        ("actuated", "i8"),  # 1: actuators on
        ("limits", "i8"),  # 1: range-of-motion stops on
        ("controlled", "i8"),  # 1: the cascade PIs run (0: motors unpowered, passive tests)
        ("limit_stiffness", _F),  # [N·m/rad]
        ("limit_damping", _F),  # [N·m·s/rad]
        ("max_speed", _F),  # divergence bound [rad/s]
    ]
)


def links_dtype(nv: int, n: int) -> np.dtype:
    """The links' workspace: state ``q, v`` [rad, rad/s] (advanced in place), the midpoint,
    the joint torques other than the springs ``tau`` [N·m] and the spring solve's (n, n)
    matrix."""
    return record_dtype(
        [
            ("q", _F, (nv,)),
            ("v", _F, (nv,)),
            ("q_mid", _F, (nv,)),
            ("v_mid", _F, (nv,)),
            ("tau", _F, (nv,)),
            ("matrix", _F, (n, n)),
        ]
    )


@njit(cache=True)
def _quantise(angle: float, resolution: float) -> float:
    """Encoder reading [rad] (floor to the resolution; 0 = ideal)."""
    if resolution == 0.0 or not math.isfinite(angle):
        return angle  # (numba's floor of NaN/inf would be a huge finite int64)
    return resolution * math.floor(angle / resolution)


def rendering_dtype(n: int, nq: int) -> np.dtype:
    """The rendered damping's state (:class:`~exo_vsa.sim.impedance.RenderedImpedance`): the
    output encoders' filtered rate and its previous reading, the filtered equilibrium rate,
    the joint damping matrix, this tick's encoder posture and the filter's constants."""
    return record_dtype(
        [
            ("velocity", _F, (n,)),  # filtered encoder rate [rad/s]
            ("previous", _F, (n,)),  # the previous control tick's encoder angles [rad]
            ("reference_rate", _F, (n,)),  # filtered equilibrium rate [rad/s]
            ("damping", _F, (n, n)),  # joint damping matrix [N·m·s/rad]
            ("measured", _F, (nq,)),  # the model's posture with the encoders' angles [rad]
            ("q_index", "i8", (n,)),  # the actuated joints' indices into q
            ("blend", _F),  # the first-order filter's blend per control tick [-]
            ("period", _F),  # control period [s]
            ("resolution", _F),  # output encoder [rad/pulse]
            ("started", "i8"),  # 1: ``previous`` holds a reading
        ]
    )


@njit(cache=True)
def damping_torque(state, q, equilibrium_rate, held: bool, out) -> None:  # noqa: ANN001
    """One control tick of the rendered damping: read the output encoders at ``q`` [rad]
    (quantised into ``state.measured``), differentiate and filter them, filter the task's
    ``equilibrium_rate`` [rad/s] (n,) the same way (``held``: no moving equilibrium, its rate
    decays), and write ``out = -D (velocity - reference_rate)`` [N·m] (n,)."""
    r = state[0]
    n = r.velocity.shape[0]
    for k in range(q.shape[0]):
        r.measured[k] = q[k]
    blend = r.blend
    for i in range(n):
        index = r.q_index[i]
        angle = _quantise(q[index], r.resolution)
        r.measured[index] = angle
        if r.started != 0:
            raw = (angle - r.previous[i]) / r.period
            r.velocity[i] += blend * (raw - r.velocity[i])
        r.previous[i] = angle
        if held:
            r.reference_rate[i] *= 1.0 - blend
        else:
            r.reference_rate[i] += blend * (equilibrium_rate[i] - r.reference_rate[i])
    r.started = 1
    for i in range(n):
        total = 0.0
        for k in range(n):
            total += r.damping[i, k] * (r.velocity[k] - r.reference_rate[k])
        out[i] = -total


@njit(cache=True)
def control(  # noqa: ANN201
    bank,  # noqa: ANN001
    joints,  # noqa: ANN001
    links,  # noqa: ANN001
    q_eq,  # noqa: ANN001
    torque_ff,  # noqa: ANN001
    patient,  # noqa: ANN001
    settings,  # noqa: ANN001
    rows,  # noqa: ANN001
    tick: int,
    sense: bool,
):
    """Sense, bound the feed-forward, run every cascade PI (on control ticks, ``sense``; the
    currents are held in between, as the hardware's zero-order hold) and actuator derivative,
    and the range-of-motion stops; writes ``links.tau`` (patient + stops) and the commands,
    currents, speeds and flags of ``row``.

    Args:
        bank: ``(actuators, controllers, plants)`` records (n each); the controllers update.
        joints: :data:`JOINT` records (n); this tick's terms are written.
        links: The :func:`links_dtype` workspace (one record; reads ``q, v``, writes ``tau``).
        q_eq, torque_ff: The task's equilibria [rad] and feed-forward torques [N·m] (n).
        patient: Patient joint torques [N·m] (n).
        settings: The :data:`SETTINGS` record (a one-record array).
        rows: The log buffer (:mod:`exo_vsa.sim.recorder`); row ``tick`` is written.
        tick: This tick's index.
        sense: A control tick: read the encoders and run the cascade PIs.

    Returns:
        -1, or the first joint whose patient torque is not finite (a NaN there would reach
        every joint through the mass matrix: it is named where it starts).

    Arrays of records, not records, cross the boundary: numba types a record argument anew on
    every call (7 us for a log row), an array in 0.3 us.
    """
    links, settings, row = links[0], settings[0], rows[tick]
    links.tau[:] = 0.0
    for i in range(joints.shape[0]):
        if not math.isfinite(patient[i]):
            return i
        j = joints[i]
        qi, vi = links.q[j.q_index], links.v[j.v_index]
        # the allocator's envelope decision holds between solves: the feed-forward is bounded
        # by the torque the allocated stiffness can hold (envelope_use), flagged if cut
        ff, cut = kn.clamp(torque_ff[i], j.torque_limit)
        row.torque_cut[i] = 1.0 if cut else 0.0
        row.q_eq[i] = q_eq[i]
        row.torque_ff[i] = ff
        row.stiffness[i] = j.stiffness
        row.patient_torque[i] = patient[i]
        if settings.actuated != 0:
            _actuate(bank, j, i, qi, vi, q_eq[i], ff, settings, row, sense)
        else:
            _idle(row, i)
        stop = _stop_torque(j, qi, vi, settings)
        row.limit_torque[i] = stop
        row.limit_contact[i] = 1.0 if stop != 0.0 else 0.0
        row.external_torque[i] = 0.0
        links.tau[j.v_index] += stop
        links.tau[j.patient_index] += patient[i]
    return -1


@njit(cache=True)
def _actuate(bank, j, i, qi, vi, q_eq, ff, settings, row, sense) -> None:  # noqa: ANN001
    """Joint ``i``: encoders and the cascade PI in impedance mode (on control ticks), the
    actuator derivative, and the linearised spring terms of the implicit solve (simulator
    module docstring)."""
    a, s, plant = bank[0][i], bank[1][i], bank[2][i]
    if sense and settings.controlled != 0:
        res = j.encoder_resolution
        phi_1 = _quantise(a.ratio_ring * (plant.theta_pos + a.rho * plant.theta_pivot), res)
        phi_2 = _quantise(a.ratio_sun * (plant.theta_pos - plant.theta_pivot), res)
        q_meas = _quantise(qi, settings.output_resolution)
        if j.fault_sensor != 0:
            phi_1, phi_2, q_meas = _sensor_fault(j, phi_1, phi_2, q_meas)
        q_meas = _measure(a, j, phi_1, phi_2, q_meas, ff)
        current_1, current_2, _ = kn.cascade_tick(
            a, s, j.stiffness, ff, q_eq, j.torque_mode == 0, phi_1, phi_2, q_meas, vi
        )
        if j.hold_currents != 0:
            current_1, current_2 = j.held_current_1, j.held_current_2
        j.commanded_1, j.commanded_2 = current_1, current_2
        j.current_1 = _driver(current_1, j.current_loss_1, j.current_cap)
        j.current_2 = _driver(current_2, j.current_loss_2, j.current_cap)
    current_1, current_2, flags = j.current_1, j.current_2, s.status_flags
    acc_pos, acc_pivot, torque_link, contact, k_spring, c_spring = kn.plant_derivative(
        a,
        plant.theta_pos,
        plant.theta_pivot,
        plant.rate_pos,
        plant.rate_pivot,
        current_1,
        current_2,
        qi,
        vi,
    )
    j.torque = torque_link
    j.e_pos = acc_pos + a.inv_pp * torque_link
    j.e_pivot = acc_pivot + a.inv_pv * torque_link
    # implicit midpoint: the spring acts over the step at w_mid = (w + w+) / 2, so
    # s = -k d - (h k / 2 + c) w_mid (simulator module docstring)
    damping = 0.5 * settings.dt * k_spring + c_spring
    j.damping = damping
    j.rhs = torque_link + (c_spring - damping) * (vi - plant.rate_pos)
    row.current_1[i] = current_1
    row.current_2[i] = current_2
    row.motor_speed_1[i] = a.ratio_ring * (plant.rate_pos + a.rho * plant.rate_pivot)
    row.motor_speed_2[i] = a.ratio_sun * (plant.rate_pos - plant.rate_pivot)
    row.hard_stop[i] = 1.0 if contact else 0.0
    row.envelope_cut[i] = 1.0 if flags & kn.FLAG_ENVELOPE_CUT else 0.0
    row.rejected[i] = 1.0 if flags & kn.FLAG_REJECTED else 0.0
    row.sensor_fault[i] = 1.0 if flags & kn.FLAG_SENSOR_FAULT else 0.0


@njit(cache=True)
def _sensor_fault(j, phi_1: float, phi_2: float, q_meas: float):  # noqa: ANN001, ANN202
    """The readings ``(phi_1, phi_2, q_out)`` [rad] with joint ``j``'s injected encoder fault
    (:data:`JOINT` ``fault_*``; :mod:`exo_vsa.safety.faults`)."""
    sensor, mode = j.fault_sensor, j.fault_mode
    reading = q_meas if sensor == 1 else (phi_1 if sensor == 2 else phi_2)
    if mode == 1:
        if math.isnan(j.fault_value):
            j.fault_value = reading  # stuck: the first faulty read is held
        reading = j.fault_value
    elif mode == 2:
        # uniform noise from a 31-bit linear congruential generator (the same in Python and
        # compiled: the product stays below 2^63)
        j.fault_seed = (j.fault_seed * 1103515245 + 12345) % 2147483648
        reading += j.fault_value * (2.0 * j.fault_seed / 2147483648.0 - 1.0)
    elif mode == 3:
        reading = math.nan
    if sensor == 1:
        return phi_1, phi_2, reading
    if sensor == 2:
        return reading, phi_2, q_meas
    return phi_1, reading, q_meas


@njit(cache=True)
def _measure(a, j, phi_1: float, phi_2: float, q_meas: float, ff: float) -> float:  # noqa: ANN001
    """Store what the controller measured (DTM kinematics, as the cascade PI reads them) for
    the supervisor, and return the output angle the controller gets: the encoder's, or, when
    the supervisor replaced it (``substitute_output``), the motor-side estimate
    ``theta_pos - tau_ff / k`` [rad] (the spring carries the feed-forward at rest)."""
    theta_ring = phi_1 / a.ratio_ring
    theta_sun = phi_2 / a.ratio_sun
    theta_pos = a.alpha * theta_ring + (1.0 - a.alpha) * theta_sun
    j.measured_q, j.measured_pos = q_meas, theta_pos
    lever = math.nan
    if math.isfinite(theta_ring) and math.isfinite(theta_sun):
        lever = laws.pivot_of_angle(a, a.alpha * (theta_ring - theta_sun))
    j.measured_pivot = lever
    if j.substitute_output == 0:
        return q_meas
    stiffness = laws.series_stiffness(a, lever) if math.isfinite(lever) else 0.0
    if not stiffness > 0.0:
        return theta_pos
    return theta_pos - ff / stiffness


@njit(cache=True)
def _driver(current: float, loss: float, cap: float) -> float:
    """The current a motor driver delivers [A] from the command: ``loss`` of it lost (1: power
    lost), limited to ``cap`` (0: no injected limit)."""
    current *= 1.0 - loss
    if cap > 0.0:
        current = kn.clamp(current, cap)[0]
    return current


@njit(cache=True)
def _idle(row, i) -> None:  # noqa: ANN001
    """The log entries of a joint without actuators (passive physics)."""
    row.current_1[i] = 0.0
    row.current_2[i] = 0.0
    row.motor_speed_1[i] = 0.0
    row.motor_speed_2[i] = 0.0
    row.hard_stop[i] = 0.0
    row.envelope_cut[i] = 0.0
    row.rejected[i] = 0.0
    row.sensor_fault[i] = 0.0


@njit(cache=True)
def _stop_torque(j, qi: float, vi: float, settings) -> float:  # noqa: ANN001
    """Range-of-motion stop torque [N·m] on the link: a stiff damped contact beyond the URDF
    limits (explicit), 0 inside them or with the stops off."""
    if settings.limits == 0:
        return 0.0
    if qi < j.lower:
        return settings.limit_stiffness * (j.lower - qi) - settings.limit_damping * min(vi, 0.0)
    if qi > j.upper:
        return settings.limit_stiffness * (j.upper - qi) - settings.limit_damping * max(vi, 0.0)
    return 0.0


@njit(cache=True)
def spring_solve(minv, acc, actuators, joints, links, settings) -> int:  # noqa: ANN001
    """The spring torques over the step ``s`` (implicit midpoint, simulator module docstring)
    from the links' acceleration at the start, the links' first acceleration and the midpoint
    state.

    Solves ``((h D / 2)^-1 + A + M^-1_aa) s = (h D / 2)^-1 r`` (symmetric positive definite:
    D > 0) by Cholesky, then adds ``M^-1[:, a] s`` to ``acc`` and ``s`` to ``links.tau``, and
    writes ``links.q_mid, links.v_mid``.

    Args:
        minv: The model's inverse mass matrix (nv, nv) [1/(kg·m^2)] (Pinocchio).
        acc: ``aba`` under ``links.tau`` (nv) [rad/s^2]; updated to include the springs.
        actuators: The bank's actuator records (n).
        joints: :data:`JOINT` records (n): reads this tick's terms, writes ``spring``.
        links: The :func:`links_dtype` workspace (one record).
        settings: The :data:`SETTINGS` record (a one-record array).

    Returns:
        -1, or the joint whose row made the system not positive definite (a NaN, or a spring
        without stiffness and damping: ``h k / 2 + c = 0``).
    """
    link, h = links[0], settings[0].dt
    failed = _solve_springs(minv, acc, actuators, joints, link, h)
    if failed < 0:
        midpoint(link, acc, h)
    return failed


@njit(cache=True)
def spring_correct(minv, acc, bank, joints, links, settings) -> int:  # noqa: ANN001
    """Solve the springs again from the step's midpoint.

    ``acc`` is ``aba`` at the links' midpoint under the other torques and the first solve's
    ``s``. Removing ``M^-1 s`` leaves the midpoint's acceleration without the springs; the
    actuators' other forces (motors, friction, the pivot's back-drive) are evaluated at their
    midpoint state too; from both the spring torque is solved once more and added back (``acc``
    updated in place). The first solve used the start's accelerations: the O(h^2) difference
    per step would make the step first-order accurate in energy. With the correction every
    force but the spring's linearisation is taken at the midpoint, and energy converges as
    h^2 (``tests/test_sim.py``).

    Returns:
        -1, or the failing joint as :func:`spring_solve`.
    """
    actuators, _, plants = bank
    link, h = links[0], settings[0].dt
    half = 0.5 * h
    for i in range(joints.shape[0]):
        a, plant, j = actuators[i], plants[i], joints[i]
        vi, spring_i = j.v_index, j.spring
        link.tau[vi] -= spring_i
        for r in range(acc.shape[0]):
            acc[r] -= minv[r, vi] * spring_i
        rate_pos = plant.rate_pos + half * (j.e_pos - a.inv_pp * spring_i)
        rate_pivot = plant.rate_pivot + half * (j.e_pivot - a.inv_pv * spring_i)
        acc_pos, acc_pivot, torque_link, _, _, _ = kn.plant_derivative(
            a,
            plant.theta_pos + half * plant.rate_pos,
            plant.theta_pivot + half * plant.rate_pivot,
            rate_pos,
            rate_pivot,
            j.current_1,
            j.current_2,
            link.q_mid[j.q_index],
            link.v_mid[vi],
        )
        j.e_pos = acc_pos + a.inv_pp * torque_link
        j.e_pivot = acc_pivot + a.inv_pv * torque_link
    return _solve_springs(minv, acc, actuators, joints, link, h)


@njit(cache=True)
def _solve_springs(minv, acc, actuators, joints, link, h: float) -> int:  # noqa: ANN001
    """The implicit midpoint spring solve (:func:`spring_solve`) on one links record: writes
    ``joints.spring``, adds ``M^-1[:, a] s`` to ``acc`` and ``s`` to ``link.tau``."""
    n, matrix = joints.shape[0], link.matrix
    for i in range(n):
        j = joints[i]
        for col in range(n):
            matrix[i, col] = minv[j.v_index, joints[col].v_index]
        hd = 0.5 * h * j.damping
        if not hd > 0.0:
            return i  # neither stiffness nor damping (a spring at pivot 0 without damping), NaN
        j.spring = (j.rhs - hd * (acc[j.v_index] - j.e_pos)) / hd
        matrix[i, i] += 1.0 / hd + actuators[i].inv_pp
    failed = _cholesky_solve(matrix, joints)
    if failed >= 0:
        return failed
    for i in range(n):
        vi, spring_i = joints[i].v_index, joints[i].spring
        link.tau[vi] += spring_i
        for r in range(acc.shape[0]):
            acc[r] += minv[r, vi] * spring_i
    return -1


@njit(cache=True)
def _cholesky_solve(matrix, joints) -> int:  # noqa: ANN001
    """Solve ``matrix s = joints.spring`` in place (Cholesky of the lower triangle); -1, or
    the row whose pivot is not positive."""
    n = joints.shape[0]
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
        value = joints[i].spring
        for k in range(i):
            value -= matrix[i, k] * joints[k].spring
        joints[i].spring = value / matrix[i, i]
    for i in range(n - 1, -1, -1):
        value = joints[i].spring
        for k in range(i + 1, n):
            value -= matrix[k, i] * joints[k].spring
        joints[i].spring = value / matrix[i, i]
    return -1


@njit(cache=True)
def midpoint(links, acc, h: float) -> None:  # noqa: ANN001
    """The explicit midpoint's half step: ``v_mid = v + h/2 acc``, ``q_mid = q + h/2 v``
    [rad/s, rad] (nq = nv: ``q + h v`` integrates the configuration) of a ``links`` record."""
    half = 0.5 * h
    for r in range(links.v.shape[0]):
        links.v_mid[r] = links.v[r] + half * acc[r]
        links.q_mid[r] = links.q[r] + half * links.v[r]


@njit(cache=True)
def half_step(links, acc, settings) -> None:  # noqa: ANN001
    """:func:`midpoint` of the workspace (one-record arrays), without actuators."""
    midpoint(links[0], acc, settings[0].dt)


@njit(cache=True)
def advance(bank, joints, links, acc, settings, t: float, rows, tick: int) -> int:  # noqa: ANN001
    """Close the tick: log the state at t, advance the actuators (rates under the spring torque
    of the step, positions by the trapezoidal rule, consistent with the spring's implicit
    midpoint) and the links (midpoint: ``q += h v_mid``, ``v += h acc``) in place, and check
    for divergence.

    Args:
        bank: ``(actuators, controllers, plants)`` records (n each); the plants advance.
        joints: :data:`JOINT` records (n).
        links: The :func:`links_dtype` workspace (one record); ``q, v`` advance to t + h.
        acc: Midpoint acceleration [rad/s^2] (``aba`` at the midpoint).
        settings: The :data:`SETTINGS` record (a one-record array).
        t: Time at the start of the tick [s].
        rows: The log buffer; row ``tick`` gets pivots, deflections, springs, ``t, q, v, a``.
        tick: This tick's index.

    Returns:
        -1, or the first diverged rate: ``i < n`` the actuator of joint ``i``, ``n + r`` the
        model's velocity ``r`` (beyond ``max_speed``, or NaN).
    """
    actuators, _, plants = bank
    links, settings, row = links[0], settings[0], rows[tick]
    n, h, limit = joints.shape[0], settings.dt, settings.max_speed
    for i in range(n):
        a, plant, j = actuators[i], plants[i], joints[i]
        spring_i = j.spring if settings.actuated != 0 else 0.0
        # logged at time t, like q, v and the commands (before the actuator update)
        row.pivot[i] = laws.pivot_of_angle(a, plant.theta_pivot)
        row.deflection[i] = links.q[j.q_index] - plant.theta_pos
        row.spring_torque[i] = spring_i
        if settings.actuated != 0:
            rate_pos = plant.rate_pos + h * (j.e_pos - a.inv_pp * spring_i)
            rate_pivot = plant.rate_pivot + h * (j.e_pivot - a.inv_pv * spring_i)
            if not (abs(rate_pos) < limit and abs(rate_pivot) < limit):
                return i
            plant.theta_pos += 0.5 * h * (plant.rate_pos + rate_pos)
            plant.theta_pivot += 0.5 * h * (plant.rate_pivot + rate_pivot)
            plant.rate_pos = rate_pos
            plant.rate_pivot = rate_pivot
    row.t = t
    diverged = -1
    for r in range(links.v.shape[0]):
        row.q[r], row.v[r], row.a[r] = links.q[r], links.v[r], acc[r]
        links.v[r] += h * acc[r]
        links.q[r] += h * links.v_mid[r]
        if diverged < 0 and not abs(links.v[r]) < limit:
            diverged = n + r
    return diverged


@njit(cache=True)
def correct_and_advance(minv, acc, bank, joints, links, settings, t: float, rows, tick: int):  # noqa: ANN001, ANN201
    """:func:`spring_correct`, then, if it solved, :func:`advance`, in one compiled call (the
    arguments as theirs). Returns ``(failed, diverged)``: ``spring_correct``'s result (the
    step is not advanced unless it is -1) and ``advance``'s (-1 if not advanced)."""
    failed = spring_correct(minv, acc, bank, joints, links, settings)
    if failed >= 0:
        return failed, -1
    return -1, advance(bank, joints, links, acc, settings, t, rows, tick)


@njit(cache=True)
def measured_pivots(bank, joints, out) -> None:  # noqa: ANN001
    """Each actuator's pivot [m] as its quantised motor encoders give it (``out``, n): the
    pivot gear angle ``(phi_1 / n_1 - phi_2 / n_2) / (1 + rho)`` (the encoders of
    :func:`_actuate`) through the pivot law, kept strictly inside (0, stroke)."""
    actuators, plants = bank[0], bank[2]
    for i in range(joints.shape[0]):
        a, plant, res = actuators[i], plants[i], joints[i].encoder_resolution
        phi_1 = _quantise(a.ratio_ring * (plant.theta_pos + a.rho * plant.theta_pivot), res)
        phi_2 = _quantise(a.ratio_sun * (plant.theta_pos - plant.theta_pivot), res)
        angle = (phi_1 / a.ratio_ring - phi_2 / a.ratio_sun) / (1.0 + a.rho)
        pivot = laws.pivot_of_angle(a, angle)
        low, high = 1e-6 * a.stroke, (1.0 - 1e-6) * a.stroke
        out[i] = low if pivot < low else (high if pivot > high else pivot)
