"""The DSO-VSA's cascade PI controller (reference section 4), discrete time, floats only.

Per tick (default 1 kHz):

1. Set points. Stiffness ``delta_d`` -> ``l_s,d`` (inverse stiffness law) ->
   ``theta_pivot,d = arccos(1 - l_s,d / R0)``. Torque ``torque_d`` -> deflection set point
   ``theta_tau,d = -torque_d / delta_meas`` with ``delta_meas`` the stiffness at the MEASURED
   pivot (so the torque does not sag while the pivot moves). At ``delta_meas`` below
   ``gains.min_stiffness`` (pivot near 0) there is no stiffness to act through: the loop
   renders no torque, only keeps ``theta_tau = 0`` (a nonzero torque is flagged envelope_cut).
2. Outer PI loops: ``thetadot_pivot,d = PI_st(theta_pivot,d - theta_pivot)``,
   ``thetadot_tau,d = PI_p(theta_tau,d - theta_tau)``, ``theta_tau = q_out - theta_pos``.
3. Allocation (inverse DTM kinematics, the paper's eqs. 22-23 erratum fixed, as
   :func:`exo_vsa.actuator.dtm.motor_rates`): ``thetadot_pos,d = thetadot_o - thetadot_tau,d``
   (measured output rate as feed-forward), ``omega_M1,d = n1 (thetadot_pos,d + (r/R)
   thetadot_pivot,d)``, ``omega_M2,d = n2 (thetadot_pos,d - thetadot_pivot,d)``; both scaled
   by one common factor if either exceeds its motor's ``max_speed`` (keeps the direction, so the
   decoupling survives the saturation; flagged).
4. Inner PI loops per motor -> current commands, saturated at the continuous current, with
   anti-windup (the integrator freezes while the output is saturated in the error's direction).

Sign convention (the whole API): ``torque`` is the torque the actuator applies to the OUTPUT
LINK [N·m], ``torque = -delta * (q_out - theta_pos)``; the paper's spring torque ``tau_d`` is its
negative.

Modes. ``stiffness = inf`` is the rigid mode: the pivot is driven to its end (l_t) and the loop
becomes position control of theta_pos. :meth:`CascadePI.update_impedance` renders the physical
spring about an equilibrium: with the link at ``q_eq`` the delivered torque is
``-delta (q_eq - theta_pos,d) = tau_ff``, so ``theta_pos,d = q_eq + tau_ff / delta``
(with ``delta = structural_stiffness`` in the rigid mode).

Bad commands. :meth:`CascadePI.check_command` raises :class:`~exo_vsa.exceptions.CommandError`
(NaN, negative stiffness, non-finite torque or equilibrium). :meth:`update` and
:meth:`update_impedance` never raise on a bad command: they hold the last valid command and set
``status.rejected``. Commands outside the envelope (torque above what the spring can hold at the
commanded stiffness, or deflection set points beyond the measured pivot's travel) are brought
inside and flagged ``status.envelope_cut``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from exo_vsa.actuator.dynamics import DynamicsParams
from exo_vsa.actuator.params import DSOVSAParams
from exo_vsa.exceptions import CommandError, ParameterError

_PI = math.pi
_INF = math.inf
_cos = math.cos
_acos = math.acos
_sqrt = math.sqrt
_isfinite = math.isfinite


@dataclass(frozen=True)
class CascadeGains:
    """Gains and limits of the cascade PI (SI units). Tuned on the default actuator.

    Attributes:
        rate: Control rate [Hz]. Default 1 kHz (reference section 4).
        pivot_kp: Pivot loop proportional gain [1/s].
        pivot_ki: Pivot loop integral gain [1/s^2]. Default 0: the pivot is not back-driven
            (no steady load), so the P term has no steady error, and an integrator overshoots
            into the travel end at the rigid end (an impact that saturates both motors).
        pivot_rate_limit: Pivot rate reference limit [rad/s]. Calibrated: with
            ``pivot_acceleration`` it makes the closed-loop 0 -> 60 mm stroke take the paper's
            0.82 s (Table I; measured to l_t - 0.05 mm). The motors' speed limits alone would
            allow 4.5 rad/s (both turn at 50x the pivot rate).
        deflection_kp: Deflection (and rigid-mode position) loop proportional gain [1/s].
        deflection_ki: Its integral gain [1/s^2].
        velocity_bandwidth: Inner motor-velocity loop bandwidth [rad/s]; the proportional gain
            is ``rotor_inertia * bandwidth / torque_constant`` [A·s/rad].
        velocity_ti: Inner loop integral time [s].
        pivot_acceleration: Limit on the pivot rate reference's slew [rad/s^2]. The motors
            can accelerate the pivot at ~100 rad/s^2 (37 N·m of pivot torque at the continuous
            currents on 0.33 kg·m^2); 60 rad/s^2 leaves current for the position loop.
        position_deceleration: Deceleration [rad/s^2] the internal-gear approach is shaped
            for (``|rate| <= sqrt(2 a |error|)``); the motors can brake it at ~80 rad/s^2
            (55.7 N·m on 0.71 kg·m^2), half is used.
        min_stiffness: Below this measured stiffness the deflection loop is inactive
            [N·m/rad] (pivot near 0: no stiffness to act through).
        envelope_margin: Fraction of the deflection envelope a set point may use [-].
        rate_filter: Time constant of the motor-rate estimate from encoder differences [s].
    """

    rate: float = 1000.0
    pivot_kp: float = 25.0
    pivot_ki: float = 0.0
    deflection_kp: float = 60.0
    deflection_ki: float = 20.0
    velocity_bandwidth: float = 300.0
    velocity_ti: float = 0.02
    pivot_acceleration: float = 60.0
    pivot_rate_limit: float = 3.95
    position_deceleration: float = 40.0
    min_stiffness: float = 0.05
    envelope_margin: float = 0.98
    rate_filter: float = 0.001

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0.0:
                raise ParameterError(name, value, "a finite value >= 0")
        for name in ("rate", "velocity_bandwidth", "velocity_ti"):
            if getattr(self, name) <= 0.0:
                raise ParameterError(name, getattr(self, name), "a value > 0")
        if not 0.0 < self.envelope_margin <= 1.0:
            raise ParameterError("envelope_margin", self.envelope_margin, "a value in (0, 1]")


@dataclass
class ControlStatus:
    """What the controller did on the last tick (flags, never silent).

    Attributes:
        current_saturated: A current command hit the continuous current.
        speed_saturated: The motor rate references were scaled to the speed limits.
        envelope_cut: The command was brought inside the actuator's envelope.
        rejected: The command was invalid and the last valid one was held.
        rigid: The rigid mode was active.
        deflection_active: The deflection loop renders torque (False in the rigid mode and below
            ``gains.min_stiffness``, where it only keeps the deflection at zero).
    """

    current_saturated: bool = False
    speed_saturated: bool = False
    envelope_cut: bool = False
    rejected: bool = False
    rigid: bool = False
    deflection_active: bool = False


@dataclass
class _Command:
    stiffness: float = 0.0
    torque: float = 0.0
    equilibrium: float = 0.0
    impedance: bool = False


class CascadePI:
    """Cascade PI of one DSO-VSA (reference section 4), state = integrators + last command.

    Args:
        params: Static actuator parameters.
        dynamics: Motor parameters (speed and current limits, inertias for the gains).
        gains: Controller gains; default :class:`CascadeGains`.

    Attributes:
        status: :class:`ControlStatus` of the last tick.
    """

    def __init__(
        self,
        params: DSOVSAParams | None = None,
        dynamics: DynamicsParams | None = None,
        gains: CascadeGains | None = None,
    ) -> None:
        self.params = params or DSOVSAParams()
        self.dynamics = dynamics or DynamicsParams()
        self.gains = gains or CascadeGains()
        p, d, g = self.params, self.dynamics, self.gains
        self.dt = 1.0 / g.rate
        self._rho = p.sun_radius / p.ring_radius
        self._alpha = p.alpha
        m1, m2 = d.motor_1, d.motor_2
        self._kv = (
            m1.rotor_inertia * g.velocity_bandwidth / m1.torque_constant,
            m2.rotor_inertia * g.velocity_bandwidth / m2.torque_constant,
        )
        self._imax = (m1.continuous_current, m2.continuous_current)
        self._wmax = (m1.max_speed, m2.max_speed)
        self._ks = d.structural_stiffness
        # Hot-path constants as plain floats (params, dynamics and gains are frozen).
        self._geometry = (
            p.ratio_ring,
            p.ratio_sun,
            p.internal_gear_radius,
            p.lever_gain,
            p.stroke,
            p.nominal_torque,
            p.max_deflection_mech,
            p.spring_max_compression,
            p.output_radius,
        )
        self._blend = self.dt / (self.dt + g.rate_filter)
        self._loop_gains = (
            g.pivot_kp,
            g.pivot_ki,
            g.pivot_rate_limit,
            g.pivot_acceleration * self.dt,  # the pivot rate reference's slew per tick
            g.min_stiffness,
            g.envelope_margin,
            g.deflection_kp,
            g.deflection_ki,
            2.0 * g.position_deceleration,
            g.velocity_ti,
        )
        self._one_minus_alpha = 1.0 - self._alpha
        # A subclass with its own set-point laws (e.g. the coupled baseline) keeps the method
        # calls; the plain DSO-VSA inlines them (same operations, same values).
        self._plain = all(
            getattr(type(self), name) is getattr(CascadePI, name)
            for name in (
                "_stiffness_at",
                "_pivot_angle_for",
                "_pivot_target",
                "_deflection_target",
                "_max_deflection",
                "_envelope",
            )
        )
        self.status = ControlStatus()
        self._last = _Command()
        #: Last tick's references (thetadot_pos,d, thetadot_pivot,d, omega_M1,d, omega_M2,d)
        #: [rad/s], after the speed saturation.
        self.rate_references = (0.0, 0.0, 0.0, 0.0)
        self.reset()

    def reset(self) -> None:
        """Zero the integrators and the rate estimator; hold a zero-stiffness, zero-torque
        command."""
        self._int_pivot = 0.0
        self._int_pos = 0.0
        self._rate_pivot_prev = 0.0
        self._int_v = [0.0, 0.0]
        self._prev_phi: tuple[float, float] | None = None
        self._omega = [0.0, 0.0]
        self._last = _Command()

    def preload(self, current_1: float, current_2: float) -> None:
        """Start the inner velocity integrators at these currents [A] (e.g. the currents that
        hold a static load at t = 0, so a simulation starts in equilibrium)."""
        self._int_v = [float(current_1), float(current_2)]

    # -------------------------------------------------------------------------- validation
    @staticmethod
    def check_command(stiffness: float, torque: float, equilibrium: float = 0.0) -> None:
        """Raise if a command is invalid (the API boundary).

        Args:
            stiffness: Desired stiffness [N·m/rad], in [0, inf] (inf: rigid mode).
            torque: Desired torque on the output link [N·m], finite.
            equilibrium: Equilibrium angle [rad], finite.

        Raises:
            CommandError: Naming the field, the value and the valid range.
        """
        if not stiffness >= 0.0:  # catches NaN
            raise CommandError("stiffness", stiffness, "a value in [0, inf] N·m/rad")
        if not math.isfinite(torque):
            raise CommandError("torque", torque, "a finite value N·m")
        if not math.isfinite(equilibrium):
            raise CommandError("equilibrium", equilibrium, "a finite value rad")

    @staticmethod
    def _valid(stiffness: float, torque: float, equilibrium: float) -> bool:
        return stiffness >= 0.0 and math.isfinite(torque) and math.isfinite(equilibrium)

    # ---------------------------------------------------------------------- geometry (floats)
    def _stiffness_at(self, lever: float) -> float:
        """Stiffness law in series with the structure [N·m/rad] (as the plant models it)."""
        p = self.params
        num = p.lever_gain * lever * lever
        gap = p.stroke - lever
        return num * self._ks / (num + self._ks * gap * gap)

    def _pivot_angle_for(self, stiffness: float) -> float:
        """theta_pivot,d [rad] for a stiffness [N·m/rad] (inverse law incl. the structure)."""
        p = self.params
        if stiffness >= self._ks:
            return math.pi
        law = stiffness * self._ks / (self._ks - stiffness)  # undo the series structure
        root = math.sqrt(law / p.lever_gain)
        lever = p.stroke * root / (1.0 + root)
        return math.acos(max(-1.0, 1.0 - lever / p.internal_gear_radius))

    def _pivot_target(self, stiffness: float, deflection: float) -> float:
        """theta_pivot,d [rad] for a desired stiffness [N·m/rad] at the measured deflection
        [rad]; the DSO-VSA's stiffness does not depend on the deflection."""
        return self._pivot_angle_for(stiffness)

    def _deflection_target(self, torque: float, stiffness: float) -> float:
        """theta_tau,d [rad] delivering ``torque`` on the link [N·m] at the measured stiffness
        [N·m/rad]: ``-torque / delta`` (linear spring)."""
        return -torque / stiffness

    def _max_deflection(self, lever: float) -> float:
        p = self.params
        gap = p.stroke - lever
        if lever <= 0.0:
            return p.max_deflection_mech
        return min(
            p.max_deflection_mech, p.spring_max_compression * gap / (p.output_radius * lever)
        )

    def _envelope(self, lever: float) -> float:
        """Torque the actuator can hold at a pivot [N·m] (spring envelope, nominal cap)."""
        p = self.params
        if lever >= p.stroke:
            return p.nominal_torque
        return min(self._stiffness_at(lever) * self._max_deflection(lever), p.nominal_torque)

    # -------------------------------------------------------------------------- the loop
    def update(
        self,
        stiffness: float,
        torque: float,
        phi_1: float,
        phi_2: float,
        q_out: float,
        v_out: float,
    ) -> tuple[float, float, ControlStatus]:
        """One tick in torque mode (never raises on a bad command).

        Args:
            stiffness: Desired stiffness [N·m/rad] (inf: rigid mode).
            torque: Desired torque on the output link [N·m] (negative of the paper's tau_d).
            phi_1: Measured (quantised) M1 rotor angle [rad].
            phi_2: Measured (quantised) M2 rotor angle [rad].
            q_out: Measured output angle [rad].
            v_out: Measured output rate [rad/s] (feed-forward).

        Returns:
            ``(current_1, current_2, status)`` [A, A, -].
        """
        return self._tick(stiffness, torque, 0.0, False, phi_1, phi_2, q_out, v_out)

    def update_impedance(
        self,
        stiffness: float,
        equilibrium: float,
        torque_ff: float,
        phi_1: float,
        phi_2: float,
        q_out: float,
        v_out: float,
    ) -> tuple[float, float, ControlStatus]:
        """One tick rendering the physical spring about an equilibrium (never raises).

        ``theta_pos,d = q_eq + torque_ff / delta_meas`` (``delta = structural_stiffness`` in the
        rigid mode): the link then feels ``torque = torque_ff - delta (q_out - q_eq)`` at every
        frequency.

        Args:
            stiffness: Desired stiffness [N·m/rad] (inf: rigid mode).
            equilibrium: Equilibrium angle q_eq of the output [rad].
            torque_ff: Feed-forward torque on the link at q_eq [N·m].
            phi_1, phi_2, q_out, v_out: Measurements as in :meth:`update`.

        Returns:
            ``(current_1, current_2, status)`` [A, A, -].
        """
        return self._tick(stiffness, torque_ff, equilibrium, True, phi_1, phi_2, q_out, v_out)

    def _tick(
        self,
        stiffness: float,
        torque: float,
        equilibrium: float,
        impedance: bool,
        phi_1: float,
        phi_2: float,
        q_out: float,
        v_out: float,
    ) -> tuple[float, float, ControlStatus]:
        (
            pivot_kp,
            pivot_ki,
            rate_limit,
            step,
            min_stiffness,
            envelope_margin,
            deflection_kp,
            deflection_ki,
            deceleration_2,
            ti,
        ) = self._loop_gains
        status = ControlStatus()
        last = self._last
        if stiffness >= 0.0 and _isfinite(torque) and _isfinite(equilibrium):
            last.stiffness, last.torque = stiffness, torque
            last.equilibrium, last.impedance = equilibrium, impedance
        else:
            status.rejected = True
            stiffness, torque = last.stiffness, last.torque
            equilibrium, impedance = last.equilibrium, last.impedance
        (
            ratio_ring,
            ratio_sun,
            gear_radius,
            lever_gain,
            stroke,
            nominal_torque,
            deflection_mech,
            spring_compression,
            output_radius,
        ) = self._geometry
        plain = self._plain
        ks = self._ks
        dt = self.dt
        rho = self._rho
        alpha = self._alpha
        # measurements -> generalised coordinates and motor rates
        theta_ring = phi_1 / ratio_ring
        theta_sun = phi_2 / ratio_sun
        theta_pos = alpha * theta_ring + self._one_minus_alpha * theta_sun
        theta_pivot = alpha * (theta_ring - theta_sun)
        prev = self._prev_phi
        if prev is None:
            prev = (phi_1, phi_2)
        blend = self._blend
        omega = self._omega
        omega_1 = omega[0] + blend * ((phi_1 - prev[0]) / dt - omega[0])
        omega_2 = omega[1] + blend * ((phi_2 - prev[1]) / dt - omega[1])
        omega[0], omega[1] = omega_1, omega_2
        self._prev_phi = (phi_1, phi_2)
        clamped = 0.0 if theta_pivot < 0.0 else (_PI if theta_pivot > _PI else theta_pivot)
        lever = gear_radius * (1.0 - _cos(clamped))
        if plain:
            num = lever_gain * lever * lever
            gap = stroke - lever
            delta_meas = num * ks / (num + ks * gap * gap)
        else:
            delta_meas = self._stiffness_at(lever)
        # 1. set points
        rigid = stiffness == _INF
        if not rigid and stiffness > ks:
            # a finite stiffness the lever cannot give (> k_struct): the rigid end is the
            # closest; brought inside and reported
            status.envelope_cut = True
        status.rigid = rigid
        if rigid:
            pivot_d = _PI
            envelope = nominal_torque
        elif plain:
            # _pivot_angle_for and _envelope inlined
            if stiffness >= ks:
                pivot_d = _PI
            else:
                law = stiffness * ks / (ks - stiffness)  # undo the series structure
                root = _sqrt(law / lever_gain)
                lever_d = stroke * root / (1.0 + root)
                cosine = 1.0 - lever_d / gear_radius
                pivot_d = _acos(cosine if cosine > -1.0 else -1.0)
            lever_d = gear_radius * (1.0 - _cos(pivot_d))
            if lever_d >= stroke:
                envelope = nominal_torque
            else:
                num = lever_gain * lever_d * lever_d
                gap = stroke - lever_d
                spring = num * ks / (num + ks * gap * gap)
                if lever_d <= 0.0:
                    travel = deflection_mech
                else:
                    travel = spring_compression * gap / (output_radius * lever_d)
                    if not travel < deflection_mech:
                        travel = deflection_mech
                envelope = spring * travel
                if nominal_torque < envelope:
                    envelope = nominal_torque
        else:
            pivot_d = self._pivot_target(stiffness, q_out - theta_pos)
            lever_d = gear_radius * (1.0 - _cos(pivot_d))
            envelope = self._envelope(lever_d)
        if torque > envelope:
            torque, status.envelope_cut = envelope, True
        elif torque < -envelope:
            torque, status.envelope_cut = -envelope, True
        # 2. outer loops
        error_pivot = pivot_d - theta_pivot
        rate_pivot_d = pivot_kp * error_pivot + self._int_pivot
        unclamped = rate_pivot_d
        if rate_pivot_d > rate_limit:
            rate_pivot_d = rate_limit
        elif rate_pivot_d < -rate_limit:
            rate_pivot_d = -rate_limit
        # pivot acceleration limit: keeps both motors inside their current limits while the
        # pivot accelerates, so the position loop keeps authority (no theta_pos drift)
        previous = self._rate_pivot_prev
        if rate_pivot_d > previous + step:
            rate_pivot_d = previous + step
        elif rate_pivot_d < previous - step:
            rate_pivot_d = previous - step
        pivot_clamped = rate_pivot_d != unclamped
        active = not rigid and delta_meas >= min_stiffness
        feedforward = 0.0 if impedance else v_out
        if rigid or delta_meas >= ks * 0.999:
            # rigid mode: position control of theta_pos through the structure
            pos_d = (equilibrium if impedance else q_out) + torque / ks
        elif not active:
            # no stiffness to act through: the deflection loop only keeps theta_tau = 0
            if torque != 0.0:
                status.envelope_cut = True
            pos_d = q_out if not impedance else equilibrium
        else:
            if plain:
                # _max_deflection inlined
                if lever <= 0.0:
                    travel = deflection_mech
                else:
                    travel = spring_compression * (stroke - lever) / (output_radius * lever)
                    if not travel < deflection_mech:
                        travel = deflection_mech
            else:
                travel = self._max_deflection(lever)
            # the spring's travel bounds the deflection the set point may reach
            bound = envelope_margin * travel
            if impedance:
                pos_d = equilibrium + torque / delta_meas
                if q_out - pos_d > bound:
                    pos_d, status.envelope_cut = q_out - bound, True
                elif q_out - pos_d < -bound:
                    pos_d, status.envelope_cut = q_out + bound, True
            else:
                if plain:
                    deflection_d = -torque / delta_meas
                else:
                    deflection_d = self._deflection_target(torque, delta_meas)
                if deflection_d > bound:
                    deflection_d, status.envelope_cut = bound, True
                elif deflection_d < -bound:
                    deflection_d, status.envelope_cut = -bound, True
                pos_d = q_out - deflection_d
        status.deflection_active = active
        # PI_p on the deflection error written as the internal-gear error:
        # e_tau = theta_tau,d - theta_tau = -(theta_pos,d - theta_pos), and
        # thetadot_pos,d = thetadot_o - PI_p(e_tau) = thetadot_o + PI_p(theta_pos,d - theta_pos).
        error_pos = pos_d - theta_pos
        correction = deflection_kp * error_pos + self._int_pos
        # braking-distance limit: the internal gear's reflected inertia (~0.7 kg·m^2) at the
        # motors' speed limit stores more energy than the spring holds, so the approach rate
        # is capped at sqrt(2 a |e|) to stop at the set point, not in the hard stop
        braking = _sqrt(deceleration_2 * abs(error_pos))
        position_clamped = False
        if correction > braking:
            correction, position_clamped = braking, True
        elif correction < -braking:
            correction, position_clamped = -braking, True
        rate_pos_d = feedforward + correction
        # 3. allocation (inverse DTM kinematics) and speed saturation
        w1_d = ratio_ring * (rate_pos_d + rho * rate_pivot_d)
        w2_d = ratio_sun * (rate_pos_d - rate_pivot_d)
        wmax_1, wmax_2 = self._wmax
        scale_1, scale_2 = abs(w1_d) / wmax_1, abs(w2_d) / wmax_2
        scale = scale_2 if scale_2 > scale_1 else scale_1
        if scale > 1.0:
            w1_d /= scale
            w2_d /= scale
            status.speed_saturated = True
            rate_pos_d /= scale
            rate_pivot_d /= scale
        else:
            # outer integrators only while the rate references are not saturated (anti-windup)
            if pivot_d >= _PI or pivot_d <= 0.0:
                # at a travel end the stop holds the pivot: no integral action into it
                self._int_pivot = 0.0
            elif not pivot_clamped:
                self._int_pivot += pivot_ki * error_pivot * dt
            if not position_clamped:
                self._int_pos += deflection_ki * error_pos * dt
        self._rate_pivot_prev = rate_pivot_d
        self.rate_references = (rate_pos_d, rate_pivot_d, w1_d, w2_d)
        # 4. inner velocity loops (unrolled, one per motor)
        integrators = self._int_v
        kp_1, kp_2 = self._kv
        limit_1, limit_2 = self._imax
        error = w1_d - omega_1
        current_1 = kp_1 * error + integrators[0]
        if current_1 > limit_1:
            current_1, status.current_saturated = limit_1, True
            if error < 0.0:
                integrators[0] += kp_1 * error * dt / ti
        elif current_1 < -limit_1:
            current_1, status.current_saturated = -limit_1, True
            if error > 0.0:
                integrators[0] += kp_1 * error * dt / ti
        else:
            integrators[0] += kp_1 * error * dt / ti
        error = w2_d - omega_2
        current_2 = kp_2 * error + integrators[1]
        if current_2 > limit_2:
            current_2, status.current_saturated = limit_2, True
            if error < 0.0:
                integrators[1] += kp_2 * error * dt / ti
        elif current_2 < -limit_2:
            current_2, status.current_saturated = -limit_2, True
            if error > 0.0:
                integrators[1] += kp_2 * error * dt / ti
        else:
            integrators[1] += kp_2 * error * dt / ti
        self.status = status
        return current_1, current_2, status
