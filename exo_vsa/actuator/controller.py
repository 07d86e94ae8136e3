"""The DSO-VSA's cascade PI controller (reference section 4), discrete time; the tick is the
compiled :func:`exo_vsa.actuator.kernels.cascade_tick`.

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

Bad measurements. A NaN, infinite or implausible encoder or rate reading (beyond
``kernels.MEASUREMENT_BOUND``, 1e7 rad or rad/s) never reaches the integrators, the rate
estimates or the references: that tick commands zero currents (the motors coast; the physical
spring alone acts on the link) and sets ``status.sensor_fault``. The next valid reading
resumes control.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from exo_vsa._numba import field_names, records
from exo_vsa.actuator import kernels as kn
from exo_vsa.actuator.dynamics import DynamicsParams
from exo_vsa.actuator.params import DSOVSAParams
from exo_vsa.actuator.records import CONTROLLER_STATE, LAW_DSO, pack_actuator
from exo_vsa.exceptions import CommandError, ParameterError
from exo_vsa.validation import check_finite_fields


@dataclass(frozen=True)
class CascadeGains:
    """Gains and limits of the cascade PI (SI units). Tuned on the default actuator.

    Attributes:
        rate: Control rate [Hz]. Default 1 kHz (reference section 4).
        pivot_kp: Pivot loop proportional gain [1/s].
        pivot_ki: Pivot loop integral gain [1/s^2]. The load back-drives the pivot toward
            soft (``-dE/dtheta_pivot``, 5.9-7.8 N·m at the envelope between 30 and 50 mm,
            :mod:`exo_vsa.actuator.dynamics`). Retuned for it: the inner velocity loops'
            integrators already carry that holding torque (a zero rate reference needs a zero
            pivot error), so the outer integrator changes nothing measurable (0 to 300 1/s^2:
            pivot error at 90 % of the 45 mm envelope, step or 1 Hz sine, within 0.001 mm of
            each other); 0 is kept, which also keeps the rigid-end approach free of integrator
            overshoot.
        pivot_feedforward: Weight of the pivot set point's rate in the pivot rate reference
            [-] (:func:`exo_vsa.actuator.kernels.cascade_tick`). 1 follows a moving stiffness
            command without the P loop's lag (the paper's 0.5 Hz stroke sine: 0.79 mm RMS
            instead of 2.6 mm; :data:`TRACKING_GAINS`, which the paper's experiments use).
            Default 0: the simulator's stiffness commands come from the allocator, a
            rate-limited sequence of solves, not a trajectory; following it faithfully makes
            the held posture depend on the allocator's rate (100 Hz vs 1 kHz: 0.40 deg apart
            after 1 s, against 0.013 deg without), so the lagging pivot stays the default there.
        feedforward_filter: Time constant of the low-pass filter on the set point's rate [s]:
            20 ms (two allocator periods at 100 Hz) smooths a staircase or a tick-to-tick
            jitter of the command; a ramp's rate still passes exactly once it has settled (the
            stroke sine's error is unchanged by it).
        pivot_rate_limit: Limit on the pivot loop's feedback rate [rad/s] (the feed-forward
            comes on top; the motors' speed limits bound the sum, 4.5 rad/s). Calibrated: with
            ``pivot_acceleration`` it makes the 90 % rise time of the closed-loop 0 -> 60 mm
            step the paper's 0.82 s (Table I, the figure its stiffness-regulation experiment
            reports); the 0.5 Hz stroke sine (pi rad/s of pivot gear rate) is carried by the
            feed-forward.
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
        backlash_compensation: Weight of the backlash inverse in the deflection set point [-]
            (:func:`exo_vsa.actuator.kernels.cascade_tick`): 1 adds the calibrated half
            clearance (``DynamicsParams.backlash / 2``, smoothed through zero) so the spring
            delivers the commanded torque; 0: the uncompensated cascade of the paper, whose
            torque then falls short by ``k backlash / 2`` (the paper's "assembly clearance").
        rate_filter: Time constant of the motor-rate estimate from encoder differences [s].
    """

    rate: float = 1000.0
    pivot_kp: float = 25.0
    pivot_ki: float = 0.0
    pivot_feedforward: float = 0.0
    feedforward_filter: float = 0.02
    deflection_kp: float = 60.0
    deflection_ki: float = 20.0
    velocity_bandwidth: float = 300.0
    velocity_ti: float = 0.02
    pivot_acceleration: float = 60.0
    pivot_rate_limit: float = 3.14
    position_deceleration: float = 40.0
    min_stiffness: float = 0.05
    envelope_margin: float = 0.98
    backlash_compensation: float = 1.0
    rate_filter: float = 0.001

    def __post_init__(self) -> None:
        check_finite_fields(self, minimum=0.0)
        for name in ("rate", "velocity_bandwidth", "velocity_ti"):
            if getattr(self, name) <= 0.0:
                raise ParameterError(name, getattr(self, name), "a value > 0")
        if not 0.0 < self.envelope_margin <= 1.0:
            raise ParameterError("envelope_margin", self.envelope_margin, "a value in (0, 1]")


#: The cascade PI with the pivot's reference-rate feed-forward on, for trajectory commands
#: (the paper's stiffness-regulation protocol; ``CascadeGains.pivot_feedforward``).
TRACKING_GAINS = CascadeGains(pivot_feedforward=1.0)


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
        sensor_fault: A measurement was NaN, infinite or implausible (beyond
            ``kernels.MEASUREMENT_BOUND``): the tick commanded zero currents and changed no
            state.
    """

    current_saturated: bool = False
    speed_saturated: bool = False
    envelope_cut: bool = False
    rejected: bool = False
    rigid: bool = False
    deflection_active: bool = False
    sensor_fault: bool = False


class CascadePI:
    """Cascade PI of one DSO-VSA (reference section 4), state = integrators + last command.

    The tick itself is :func:`exo_vsa.actuator.kernels.cascade_tick` (compiled); this class
    holds its records: the constants (:data:`~exo_vsa.actuator.records.ACTUATOR`) and the
    state (:data:`~exo_vsa.actuator.records.CONTROLLER_STATE`), or a view of a bank's row
    (``state=``: the simulator's bank owns the state of its controllers).

    Args:
        params: Static actuator parameters.
        dynamics: Motor parameters (speed and current limits, inertias for the gains).
        gains: Controller gains; default :class:`CascadeGains`.

    Attributes:
        law: Spring law the set points invert (``records.LAW_DSO``; the coupled baseline
            overrides it).
        constants: The :data:`~exo_vsa.actuator.records.ACTUATOR` record the tick reads.
        state: The :data:`~exo_vsa.actuator.records.CONTROLLER_STATE` record it updates.
    """

    law = LAW_DSO

    def __init__(
        self,
        params: DSOVSAParams | None = None,
        dynamics: DynamicsParams | None = None,
        gains: CascadeGains | None = None,
    ) -> None:
        self.params = params or DSOVSAParams()
        self.dynamics = dynamics or DynamicsParams()
        self.gains = gains or CascadeGains()
        self.dt = 1.0 / self.gains.rate
        self.constants = pack_actuator(self.params, self.dynamics, self.gains, self.law)
        self.state = records(CONTROLLER_STATE)[0]
        self.reset()

    @property
    def status(self) -> ControlStatus:
        """:class:`ControlStatus` of the last tick (also when the simulator's compiled bank
        ran it)."""
        return status_from_flags(int(self.state["status_flags"]))

    @property
    def rate_references(self) -> tuple[float, float, float, float]:
        """Last tick's references (thetadot_pos,d, thetadot_pivot,d, omega_M1,d, omega_M2,d)
        [rad/s], after the speed saturation."""
        s = self.state
        return (
            float(s["rate_pos_ref"]),
            float(s["rate_pivot_ref"]),
            float(s["w1_ref"]),
            float(s["w2_ref"]),
        )

    def reset(self) -> None:
        """Zero the integrators and the rate estimator; hold a zero-stiffness, zero-torque
        command."""
        for name in field_names(CONTROLLER_STATE):
            self.state[name] = 0

    def preload(self, current_1: float, current_2: float) -> None:
        """Start the inner velocity integrators at these currents [A] (e.g. the currents that
        hold a static load at t = 0, so a simulation starts in equilibrium)."""
        self.state["int_v_1"] = float(current_1)
        self.state["int_v_2"] = float(current_2)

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
        current_1, current_2, flags = kn.cascade_tick(
            self.constants,
            self.state,
            float(stiffness),
            float(torque),
            float(equilibrium),
            impedance,
            float(phi_1),
            float(phi_2),
            float(q_out),
            float(v_out),
        )
        return current_1, current_2, status_from_flags(flags)


def status_from_flags(flags: int) -> ControlStatus:
    """The :class:`ControlStatus` of a kernel's ``FLAG_*`` bits."""
    return ControlStatus(
        bool(flags & kn.FLAG_CURRENT_SATURATED),
        bool(flags & kn.FLAG_SPEED_SATURATED),
        bool(flags & kn.FLAG_ENVELOPE_CUT),
        bool(flags & kn.FLAG_REJECTED),
        bool(flags & kn.FLAG_RIGID),
        bool(flags & kn.FLAG_DEFLECTION_ACTIVE),
        bool(flags & kn.FLAG_SENSOR_FAULT),
    )
