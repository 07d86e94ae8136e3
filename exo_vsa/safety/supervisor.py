"""The safety supervisor: plausibility checks between the allocator and the controllers, and
documented reactions, each a logged event.

The simulator calls :meth:`Supervisor.supervise` once a tick, after the allocator and the task
and before the cascade PIs (``Simulator(..., supervisor=SupervisorSettings())``). It reads what
the controllers measured on the last control tick (the :data:`exo_vsa.sim.kernel.JOINT`
``measured_*`` and ``commanded_*`` fields), runs its checks in one compiled loop
(:func:`check`), and on a detection (Python, once per event) latches a reaction; the active
reactions are then applied to the commands in a second compiled loop (:func:`enforce`).

Checks (per joint unless said; thresholds in :class:`SupervisorSettings`) -> reaction:

- ``sensor``: a reading is NaN, inf or absurd -> ``estimate`` (output side) or ``ramp``
  (motor side).
- ``output_encoder``: the output encoder departs from the tachometer's trapezoidal integral at
  the tick it was read (by more than the tolerance plus the rate's change over the step) ->
  ``estimate``.
- ``deflection_implausible``: the deflection implied by the motor encoders (DTM kinematics) and
  the output encoder is beyond the spring's stop
  (:func:`~exo_vsa.actuator.kernels.contact_deflection`) -> ``estimate`` or ``ramp`` (as
  ``sensor``).
- ``deflection_near_stop``: the deflection approaches the stop -> ``report`` (the spring's
  hard stop is the actuator's designed end; giving way made the forces larger, see
  :meth:`Supervisor._react`).
- ``torque_rate``: the filtered rate of the measured spring torque -> ``compliant``.
- ``driver``: a driver delivers less current than commanded -> ``hold`` (a motor delivers
  nothing: power lost, on a joint driving the patient) or ``compliant`` (less: a lowered
  current limit; or power lost on a joint the patient leads).
- ``cuff_force`` (arm-wide): a cuff's force, estimated from the measured spring torques over
  the cuffs' lever arms (:mod:`exo_vsa.safety.cuffs`), beyond its body region's quasi-static
  limit -> ``yield`` on every joint; ``hold`` (none) when a spring has reached its hard stop
  (the push pins the arm there: giving way would release it into the range-of-motion stop).
- ``command_age`` (arm-wide): the controllers' commands are stale (latency, jitter) -> ``report``
  (holding the posture or softening made the forces larger than 50 ms late commands did).
- ``allocator`` (arm-wide): no allocation for several periods -> ``hold_allocation``.

Reactions (latched until the run ends; a supervisor on hardware latches until a reset):

- ``stop`` (with every detection that reacts, i.e. not ``report``): the joints driving the
  patient, those at least ``drive_stiffness`` stiff at the detection (the exoskeleton leads:
  passive-rom), come to rest along ``q0 + v0 tau (1 - exp(-t / tau))`` from the task's
  equilibrium and rate, with the task's feed-forward of that tick: the exercise does not go on
  with a fault. Joints the patient leads (assist-reaching's 20-130 N·m/rad) keep their task: a
  patient who keeps reaching would push against them.

- ``estimate``: the controller's output encoder is replaced by the motor-side estimate
  ``theta_pos - tau_ff / k``; the task's commands are kept (or stopped, above). The spring is
  mechanical: the stiffness is still rendered about the equilibrium without the faulty
  encoder.
- ``hold``: the joint's equilibrium is held at its last trusted position (the integrated
  tachometer's).
- ``compliant``: the stiffness drops to the safe compliant one (the softest whose torque
  envelope still carries the feed-forward, at least ``safe_stiffness``); the task's equilibrium
  is kept.
- ``yield``: the cascade PI switches to torque mode with the task's feed-forward (gravity
  compensation) alone: the internal gear follows the link, the joint gives way to the patient;
  within ``yield_margin`` of a range-of-motion stop it holds at the margin instead.
- ``ramp``: both motors' currents are ramped to zero over ``ramp_time`` (the motor side cannot
  be trusted); the actuator is then a passive spring. On a joint driving the patient (at least
  ``drive_stiffness``) it is ``hold_currents`` instead: the drivers get, open loop, the
  currents of the tick before the faulty reading (the joint keeps carrying the arm's weight;
  passive, it let the arm fall about it while the stopped joints held).
- ``hold_allocation``: the last allocation is kept (it is valid; the allocator's torque bound
  still applies).

Each detection is a :class:`~exo_vsa.safety.events.SafetyEvent` (``kind="detected"``, the check,
the reaction and the measured value in ``details``); the campaign reports its detection delay
from the fault's start (:mod:`exo_vsa.safety.campaign`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from exo_vsa._numba import njit, record_dtype, records
from exo_vsa.actuator import kernels as kn
from exo_vsa.actuator import laws
from exo_vsa.safety.cuffs import CUFF_LIMITS, cuff_force_map, cuff_frames
from exo_vsa.safety.events import SafetyEvent
from exo_vsa.validation import check_finite_fields

if TYPE_CHECKING:
    from exo_vsa.sim.simulator import Simulator

#: Check names, by code (:func:`check` returns ``joint * 16 + code``; joint -1 for arm-wide).
CHECKS = (
    "",
    "sensor",
    "output_encoder",
    "deflection_implausible",
    "deflection_near_stop",
    "torque_rate",
    "driver",
    "cuff_force",
    "command_age",
    "allocator",
)
#: Reaction names, by code.
REACTIONS = (
    "none",
    "hold",
    "compliant",
    "ramp",
    "yield",
    "estimate",
    "hold_allocation",
    "report",
    "hold_currents",  # the code of ``ramp`` on a joint driving the patient (module docstring)
)
_HOLD, _COMPLIANT, _RAMP, _YIELD, _ESTIMATE = 1, 2, 3, 4, 5


@dataclass(frozen=True)
class SupervisorSettings:
    """Thresholds of the supervisor's checks and parameters of its reactions (SI).

    Attributes:
        tachometer_tolerance: Output encoder vs integrated tachometer when the encoder was
            read [rad] (plus the joint's speed times ``control_period - dt`` when the control
            period is longer than the step). Default 0.02 (1.1 deg: 52 output encoder counts,
            far above quantisation and integration drift).
        implausible_margin: Implied deflection beyond this multiple of the stop deflection is
            implausible [-]. Default 1.2 (the hard stop is stiff: a real deflection cannot go
            20 % beyond it).
        near_stop: Deflection beyond this fraction of the stop deflection trips
            ``deflection_near_stop`` [-]. Default 0.85.
        torque_rate_limit: Filtered spring torque rate limit [N·m/s]. Default 3000 (libfranka
            limits the commanded rate to 1000; the measured rate here carries quantisation noise
            of ~200 N·m/s after the filter).
        torque_rate_filter: Time constant of the rate filter [s]. Default 0.02.
        current_tolerance: Commanded minus delivered current [A] that counts as a driver
            fault. Default 0.5.
        current_time: For how long [s]. Default 0.005.
        cuff_fraction: A cuff force beyond this fraction of its quasi-static limit trips
            ``cuff_force`` [-]. Default 1.0 (the online estimate, from the measured spring
            torques, runs above the logged one: the exoskeleton links' inertia is in it).
        command_age_limit: Oldest acceptable command [s]. Default 0.02 (20 control periods).
        allocation_age_limit: Oldest acceptable allocation [s]. Default 0.05 (5 periods).
        safe_stiffness: Lowest stiffness of the ``compliant`` reaction [N·m/rad]. Default 20.
        yield_rate: Fastest the ``yield`` reaction moves the equilibrium [rad/s]. Default 1.0
            (the internal gear's reflected inertia, ~0.7 kg·m^2, must be stopped again).
        yield_margin: ``yield`` keeps the equilibrium this far inside the range-of-motion stops
            [rad]. Default 0.1.
        ramp_time: Current ramp-down time of ``ramp`` [s]. Default 0.02: the motor side is
            not to be trusted, so its currents stop fast (0.3 s let the garbage currents throw
            the arm: 581 N at the forearm cuff against 27 N with 20 ms, campaign).
        settle_time: Checks start after this much of the run [s] (the start's transients).
            Default 0.02.
        drive_stiffness: A joint at least this stiff at a detection is driving the patient
            (module docstring, ``stop``) [N·m/rad]. Default 1000: a patient's own effort of a
            few N·m (the assist-reaching patient's: 1-4 N·m) moves it by under 0.25 deg, so
            the exoskeleton leads the motion (passive-rom's 3000 N·m/rad); below it the
            patient shares the lead (assist-reaching's 20-130 N·m/rad) and the task goes on:
            stopping it there made the patient push against the stopped joint (campaign:
            25-32 N at the forearm cuff against 16 N).
        stop_time: Time constant of the controlled stop [s]: a driving joint's equilibrium
            decelerates as ``q0 + v0 tau (1 - exp(-t / tau))`` from its position ``q0`` and
            rate ``v0`` at the detection. Default 0.15: stopping passive-rom's fastest motion
            (25 deg/s = 0.44 rad/s) takes 2.9 rad/s^2 at first, about 1.5 N·m on the
            ~0.5 kg·m^2 of exoskeleton and arm (6 N at a cuff 0.25 m out), where a step to
            rest would put 0.44 rad/s into a 3000 N·m/rad spring (12 N·m); it travels 0.07
            rad (4 deg) further.
    """

    tachometer_tolerance: float = 0.02
    implausible_margin: float = 1.2
    near_stop: float = 0.85
    torque_rate_limit: float = 3000.0
    torque_rate_filter: float = 0.02
    current_tolerance: float = 0.5
    current_time: float = 0.005
    cuff_fraction: float = 1.0
    command_age_limit: float = 0.02
    allocation_age_limit: float = 0.05
    safe_stiffness: float = 20.0
    yield_rate: float = 5.0
    yield_margin: float = 0.2
    ramp_time: float = 0.02
    settle_time: float = 0.02
    drive_stiffness: float = 1000.0
    stop_time: float = 0.15

    def __post_init__(self) -> None:
        check_finite_fields(
            self, 0.0, tuple(self.__dataclass_fields__), positive=("ramp_time", "stop_time")
        )


#: Per joint: the supervisor's state and latched reaction.
SUPERVISED_JOINT = record_dtype(
    [
        ("q_tach", "f8"),  # integrated tachometer [rad]
        ("v_prev", "f8"),  # the last tick's tachometer rate [rad/s]
        ("q_read", "f8"),  # the tachometer's integral when the checked reading was taken [rad]
        ("rate_change", "f8"),  # the rate's change over the step up to q_read [rad/s]
        ("step_change", "f8"),  # the rate's change over this tick's step [rad/s]
        ("short", "f8"),  # the driver's largest current shortfall [A]
        ("torque_prev", "f8"),  # last measured spring torque [N·m]
        ("torque_rate", "f8"),  # its filtered rate [N·m/s]
        ("mismatch_time", "f8"),  # how long a driver has delivered less than commanded [s]
        ("tripped", "i8"),  # bit per check code: already reported
        ("reaction", "i8"),  # latched reaction code
        ("hold_q", "f8"),  # held equilibrium [rad]
        ("value", "f8"),  # the value that tripped the last check
    ]
)

#: The run's thresholds and the arm-wide state.
SUPERVISED_ARM = record_dtype(
    [
        ("tachometer_tolerance", "f8"),
        ("implausible_margin", "f8"),
        ("near_stop", "f8"),
        ("torque_rate_limit", "f8"),
        ("rate_blend", "f8"),  # dt / torque_rate_filter
        ("current_tolerance", "f8"),
        ("current_time", "f8"),
        ("output_resolution", "f8"),  # [rad]
        ("safe_stiffness", "f8"),
        ("yield_rate", "f8"),
        ("yield_margin", "f8"),
        ("dt", "f8"),
        ("reading_lag", "f8"),  # how much older the encoder reading is than the tachometer [s]
        ("tripped", "i8"),  # bit per arm-wide check
        ("value", "f8"),
    ]
)


def cuff_dtype(n: int, cuffs: int) -> np.dtype:
    """The cuff check's inputs, refreshed at the allocator's rate: the lever-arm map (6 * cuffs,
    n) [1/m], the exoskeleton links' own gravity torques (n) [N·m] and each cuff's threshold
    (cuffs) [N]."""
    return record_dtype(
        [
            ("force_map", "f8", (max(1, 6 * cuffs), n)),
            ("gravity_exo", "f8", (n,)),
            ("threshold", "f8", (max(1, cuffs),)),
            ("force", "f8", (max(1, cuffs),)),
        ]
    )


@njit(cache=True)
def check(joints, actuators, supervised, arm, cuff, v, t: float, first: bool) -> int:  # noqa: ANN001
    """Run every check once (module docstring) on the controllers' last measurements and the
    tachometers ``v`` [rad/s] (the true rates, indexed by ``joints.v_index``); ``first``: the
    tick's first call (it advances the tachometers, filters and timers; a call after a
    detection in the same tick only checks again).

    Returns:
        -1, or the first new detection as ``joint * 16 + check`` (``joint = -1`` for the
        arm-wide ``cuff_force``: a negative value below -1); its bit is set so that it is
        reported once.
    """
    a_rec, c_rec = arm[0], cuff[0]
    n = joints.shape[0]
    found = -1
    cuff_torque = np.zeros(n)
    for i in range(n):
        j, s, a = joints[i], supervised[i], actuators[i]
        vi = v[j.v_index]
        q_meas, pos, pivot = j.measured_q, j.measured_pos, j.measured_pivot
        finite = math.isfinite(q_meas) and math.isfinite(pos) and math.isfinite(pivot)
        bound = kn.MEASUREMENT_BOUND
        finite = finite and abs(q_meas) < bound and abs(pos) < bound
        # the spring torque from the tachometer's position: a faulty output encoder must not
        # read as a cuff force (it is caught by its own check)
        stiffness = laws.series_stiffness(a, pivot) if finite else 0.0
        if first:
            # the state advances once a tick (a tick with several detections calls this again:
            # integrating again would double the step; the campaign's push showed 0.04 rad)
            # the encoder was read on the last tick, after that tick's check had integrated
            # the tachometer to the same instant: the check compares the reading with the
            # integral as it stands now, before this tick's increment (the integral a tick
            # older, compared before, lagged by the speed times a step: 0.021 rad at the
            # push's 21 rad/s on the misaligned arm, read as an output-encoder fault)
            s.q_read = s.q_tach
            # trapezoidal: the links move by their midpoint rate; the rate's change over a
            # step bounds that step's integration error (a spring reaching its hard stop
            # under a patient's push changes the rate by rad/s within a step): the check
            # allows for the step that ended at the reading
            s.q_tach += 0.5 * (vi + s.v_prev) * a_rec.dt
            s.rate_change = s.step_change
            s.step_change = abs(vi - s.v_prev)
            s.v_prev = vi
            deflection = (s.q_tach - pos) if finite else 0.0
            torque = -stiffness * deflection
            s.torque_rate += a_rec.rate_blend * (
                (torque - s.torque_prev) / a_rec.dt - s.torque_rate
            )
            s.torque_prev = torque
            short = max(
                abs(j.commanded_1) - abs(j.current_1), abs(j.commanded_2) - abs(j.current_2)
            )
            s.short = short
            if short > a_rec.current_tolerance:
                s.mismatch_time += a_rec.dt
            else:
                s.mismatch_time = 0.0
        q_read, short, rate_change = s.q_read, s.short, s.rate_change
        cuff_torque[i] = -stiffness * ((s.q_tach - pos) if finite else 0.0) - c_rec.gravity_exo[i]
        if found >= 0 or s.reaction != 0:
            continue
        code, value = 0, 0.0
        stop = kn.contact_deflection(a, pivot) if finite else math.inf
        if not finite:
            code = 1
        elif abs(q_meas - q_read) > (
            a_rec.tachometer_tolerance + abs(vi) * a_rec.reading_lag + rate_change * a_rec.dt
        ):
            code, value = 2, q_meas - q_read
        elif abs(q_meas - pos) > a_rec.implausible_margin * stop + 3.0 * a_rec.output_resolution:
            code, value = 3, (q_meas - pos) / stop
        elif abs(q_meas - pos) > a_rec.near_stop * stop:
            code, value = 4, (q_meas - pos) / stop
        elif abs(s.torque_rate) > a_rec.torque_rate_limit:
            code, value = 5, s.torque_rate
        elif s.mismatch_time >= a_rec.current_time:
            code, value = 6, short
        if code != 0 and not (s.tripped >> code) & 1:
            s.tripped |= 1 << code
            s.value = value
            found = i * 16 + code
        elif finite and first:
            # a slow pull toward the encoder keeps the integration drift bounded (1 s); the
            # drift as it stood at the reading's tick (the integral since includes this step)
            s.q_tach += a_rec.dt * (q_meas - q_read)
    if found >= 0:
        return found
    fm = c_rec.force_map
    for c in range(c_rec.threshold.shape[0]):
        total = 0.0
        for r in range(6 * c, 6 * c + 6):
            component = 0.0
            for i in range(n):
                component += fm[r, i] * cuff_torque[i]
            total += component * component
        c_rec.force[c] = math.sqrt(total)
        over = c_rec.threshold[c] > 0.0 and c_rec.force[c] > c_rec.threshold[c]
        if over and not (a_rec.tripped >> 7) & 1:
            a_rec.tripped |= 1 << 7
            a_rec.value = c_rec.force[c]
            return -16 + 7
    return -1


@njit(cache=True)
def enforce(joints, actuators, supervised, arm, q_eq, torque_ff) -> None:  # noqa: ANN001
    """Apply the latched reactions to this tick's commands (in place): ``hold`` the held
    equilibrium; ``compliant`` the safe stiffness and an equilibrium at the trusted position
    (``ramp`` is the currents', applied by :class:`Supervisor`)."""
    a_rec = arm[0]
    for i in range(joints.shape[0]):
        j, s, a = joints[i], supervised[i], actuators[i]
        if s.reaction == _HOLD:
            q_eq[i] = s.hold_q
        elif s.reaction == _COMPLIANT or s.reaction == _YIELD:
            if s.reaction == _YIELD:
                trusted = j.measured_q
                if j.substitute_output != 0 or not math.isfinite(trusted):
                    trusted = s.q_tach
                # follow the arm (torque mode: the feed-forward alone, the internal gear moving
                # with the link) inside the range of motion; near a stop, hold at the margin
                low, high = j.lower + a_rec.yield_margin, j.upper - a_rec.yield_margin
                inside = low <= trusted <= high
                j.torque_mode = 1 if inside else 0
                s.hold_q = min(max(trusted, low), high)
                q_eq[i] = s.hold_q
                continue  # the pivot stays: the motors' speed goes to following
            law = laws.stiffness_for_torque(a, abs(torque_ff[i]) / 0.8)
            floor = laws.in_series(law, a.structural_stiffness)
            safe = a_rec.safe_stiffness if a_rec.safe_stiffness > floor else floor
            if j.stiffness > safe:
                j.stiffness = safe
            j.torque_limit = laws.torque_envelope(a, laws.law_for_series(a, j.stiffness))


class Supervisor:
    """The supervisor of one simulator run (module docstring).

    Args:
        sim: The simulator (its joints, bank and model; ``sim.events`` gets the detections).
        settings: Thresholds and reaction parameters.
    """

    def __init__(self, sim: Simulator, settings: SupervisorSettings) -> None:
        self.settings = s = settings
        n = sim.n
        self.supervised = records(SUPERVISED_JOINT, n)
        for i in range(n):
            q0 = float(sim.q[sim.exo.q_indices[i]])
            for name in ("q_tach", "q_read"):
                self.supervised[i][name] = q0
            sim.joints[i]["measured_q"] = q0
        arm = self.arm = records(SUPERVISED_ARM)
        for name in (
            "tachometer_tolerance",
            "implausible_margin",
            "near_stop",
            "torque_rate_limit",
            "current_tolerance",
            "current_time",
            "safe_stiffness",
            "yield_rate",
            "yield_margin",
        ):
            arm[0][name] = getattr(s, name)
        arm[0]["rate_blend"] = min(1.0, sim.dt / s.torque_rate_filter)
        arm[0]["output_resolution"] = sim.settings.output_encoder_resolution
        arm[0]["dt"] = sim.dt
        # the controllers read the encoder on the last control tick: the check compares it
        # with the tachometer's integral up to that tick (``q_read``); a control period
        # longer than the step leaves the reading up to ``control_period - dt`` older, allowed
        # for at the joint's speed (at 20 rad/s, a patient's push, 1 ms is 0.02 rad: the
        # whole tolerance; the campaign's push tripped the check falsely before)
        arm[0]["reading_lag"] = sim.settings.control_period - sim.dt
        self.cuffs = cuff_frames(sim.exo)
        self.cuff = records(cuff_dtype(n, len(self.cuffs)))
        thresholds = [s.cuff_fraction * CUFF_LIMITS[name].quasi_static for name in self.cuffs]
        # with compliant cuffs (issue 14) the cuffs' own forces are measured (load cells in the
        # straps: the last tick's cuff wrenches); the lever-arm estimate is for a welded arm
        self._measured = thresholds if getattr(sim, "cuffs", None) is not None else []
        for c, threshold in enumerate(thresholds):
            self.cuff[0]["threshold"][c] = 0.0 if self._measured else threshold
        self._data = sim.exo.model.createData()  # the controller's model (exo + welded arm)
        self._arm_data = sim.exo.arm_model.createData() if sim.exo.arm_model is not None else None
        self.active = False  # a reaction is latched (enforce runs)
        self._ramps: list[tuple[int, float]] = []  # (joint, start time)
        self._seen_currents = np.column_stack(
            (sim.joints["current_1"], sim.joints["current_2"])
        ).copy()
        self._trusted_currents = self._seen_currents.copy()
        self._last_allocation: Any = None
        self._allocation_time = 0.0
        self._allocation_tripped = self._age_tripped = False
        self._refresh_every = sim.allocate_every
        # the controlled stop: onset [s]; per joint, stopping or not, the task's equilibrium
        # [rad], its rate [rad/s] and the task's own feed-forward [N·m] at the onset
        self._stop_start: float | None = None
        self._stopping = np.zeros(n, dtype=bool)
        self._stop_q = self._stop_rate = self._stop_ff = np.zeros(n)
        self._previous_q_eq: np.ndarray | None = None

    def supervise(
        self, sim: Simulator, t: float, q_eq: np.ndarray, torque_ff: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Check, react, and return the commands the controllers get (copies when changed)."""
        self._last_q_eq, self._last_ff = q_eq, torque_ff
        if sim.tick % self._refresh_every == 0:
            self._refresh(sim, t)
        if t >= self.settings.settle_time:
            joints, actuators = sim.joints, sim.bank.actuators
            first = True
            while True:
                found = check(
                    joints, actuators, self.supervised, self.arm, self.cuff, sim._v, t, first
                )
                first = False
                if found == -1:
                    break
                self._react(sim, t, found, torque_ff)
            if self._measured:
                self._check_measured_cuffs(sim, t, torque_ff)
        task_q_eq = q_eq
        if self.active:
            q_eq, torque_ff = q_eq.copy(), torque_ff.copy()
            enforce(sim.joints, sim.bank.actuators, self.supervised, self.arm, q_eq, torque_ff)
        if self._stop_start is not None:
            self._stopped(sim, t, q_eq, torque_ff)
        self._previous_q_eq = np.array(task_q_eq, dtype=float)
        for joint, start in self._ramps:
            fraction = min(1.0, (t - start) / self.settings.ramp_time)
            for motor in ("current_loss_1", "current_loss_2"):
                sim.joints[joint][motor] = max(float(sim.joints[joint][motor]), fraction)
        # the currents of the tick before the last (those the controllers computed before
        # the reading a detection on this tick comes from)
        self._trusted_currents, self._seen_currents = (
            self._seen_currents,
            np.column_stack((sim.joints["current_1"], sim.joints["current_2"])).copy(),
        )
        return q_eq, torque_ff

    def _begin_stop(self, sim: Simulator, t: float) -> None:
        """Start the controlled stop (once, at the first detection that reacts): the joints
        driving the patient (stiffness at least ``drive_stiffness``) decelerate to rest from
        the task's equilibrium and rate at ``t`` [s], with the task's own feed-forward of that
        tick (the rendered damping stays live)."""
        if self._stop_start is not None:
            return
        q_eq = np.array(self._last_q_eq, dtype=float)
        previous = self._previous_q_eq
        self._stop_start = t
        self._stopping = np.asarray(sim.joints["stiffness"]) >= self.settings.drive_stiffness
        self._stop_q = q_eq
        self._stop_rate = np.zeros(sim.n) if previous is None else (q_eq - previous) / sim.dt
        self._stop_ff = np.array(self._last_ff, dtype=float) - sim._rendered
        self.active = True

    def _stopped(self, sim: Simulator, t: float, q_eq: np.ndarray, torque_ff: np.ndarray) -> None:
        """The controlled stop on this tick's commands (in place: copies already), for the
        stopping joints without a reaction of their own or on their motor-side estimate."""
        tau = self.settings.stop_time
        fraction = 1.0 - math.exp(-(t - self._stop_start) / tau)  # type: ignore[operator]
        for i in np.flatnonzero(self._stopping):
            if int(self.supervised[i]["reaction"]) in (0, _ESTIMATE):
                q_eq[i] = self._stop_q[i] + self._stop_rate[i] * tau * fraction
                torque_ff[i] = self._stop_ff[i] + sim._rendered[i]

    def _check_measured_cuffs(self, sim: Simulator, t: float, torque_ff: np.ndarray) -> None:
        """The ``cuff_force`` check on the cuffs' measured forces (upper arm, then forearm)."""
        arm = self.arm[0]
        if (int(arm["tripped"]) >> 7) & 1:
            return
        wrench = sim.cuffs.wrench  # type: ignore[union-attr]
        for c, threshold in enumerate(self._measured):
            force = math.sqrt(wrench[c, 0] ** 2 + wrench[c, 1] ** 2 + wrench[c, 2] ** 2)
            if force > threshold:
                arm["tripped"] = int(arm["tripped"]) | (1 << 7)
                arm["value"] = force
                self._react(sim, t, -16 + 7, torque_ff)
                return

    def _refresh(self, sim: Simulator, t: float) -> None:
        """At the allocator's rate: the cuff check's lever arms and the exoskeleton's own
        gravity at the present posture, and the allocation and command ages."""
        q = sim._task_q  # the exoskeleton's joints (the model the lever arms are on)
        record = self.cuff[0]
        if self.cuffs:
            record["force_map"][:] = cuff_force_map(sim.exo, q, self._data)
        if self._arm_data is not None:
            zero = np.zeros(sim.exo.model.nv)
            total = pin.rnea(sim.exo.model, self._data, q, zero, zero)
            arm = pin.rnea(sim.exo.arm_model, self._arm_data, q, zero, zero)
            record["gravity_exo"][:] = (total - arm)[list(sim.exo.v_indices)]
        if sim.allocation is not self._last_allocation:
            self._last_allocation, self._allocation_time = sim.allocation, t
        age = t - self._allocation_time
        if age > self.settings.allocation_age_limit and not self._allocation_tripped:
            self._allocation_tripped = True
            self._event(sim, t, None, "allocator", "hold_allocation", age)
        command_age = float(getattr(sim.faults, "command_age", 0.0) or 0.0)
        if command_age > self.settings.command_age_limit and not self._age_tripped:
            # reported: holding the posture or softening the joints under 50 ms of latency made
            # the cuff forces larger than the late commands did (the campaign measured both)
            self._age_tripped = True
            self._event(sim, t, None, "command_age", "report", command_age)

    def _react(self, sim: Simulator, t: float, found: int, torque_ff: np.ndarray) -> None:
        """Latch the reaction of a detection (module docstring's table) and log it."""
        joint, code = divmod(found, 16)
        name = CHECKS[code]
        if code != 4:  # every detection with a reaction stops the driving joints
            self._begin_stop(sim, t)
        if joint < 0:
            # the arm gives way only when every spring can: once one has reached its hard
            # stop (``deflection_near_stop`` reported) the push pins the arm there, rigid;
            # giving way at that joint in torque mode releases the push into the
            # range-of-motion stop (the internal gear, ~0.7 kg·m^2, cannot follow the link
            # under it), and at the others only turns the arm about the pinned joint: the
            # joints hold and the cuffs carry the patient's push (reported as such)
            pinned = any((int(s["tripped"]) >> 4) & 1 for s in self.supervised)
            if pinned:
                self._event(sim, t, None, name, "hold", float(self.arm[0]["value"]))
                return
            for i in range(sim.n):
                self._latch(sim, i, _YIELD)
            self._event(sim, t, None, name, "yield", float(self.arm[0]["value"]))
            return
        s, j = self.supervised[joint], sim.joints[joint]
        output_agrees = (
            math.isfinite(float(j["measured_q"]))
            and abs(float(j["measured_q"]) - float(s["q_read"]))
            <= self.settings.tachometer_tolerance
        )
        if code in (1, 3):
            reaction = _RAMP if output_agrees else _ESTIMATE
        elif code == 2:
            reaction = _ESTIMATE
        elif code == 6:
            delivered = max(abs(float(j["current_1"])), abs(float(j["current_2"])))
            lost = min(abs(float(j["current_1"])), abs(float(j["current_2"]))) < 1e-9
            # a lost motor holds a joint that drives the patient; one the patient leads
            # (below ``drive_stiffness``) keeps its task at the safe compliant stiffness:
            # holding it made the patient push against it (campaign, assist-reaching on the
            # misaligned arm: 18.3 N at the forearm cuff against 16.5 N unsupervised)
            driving = float(j["stiffness"]) >= self.settings.drive_stiffness
            reaction = _HOLD if (lost or delivered < 1e-9) and driving else _COMPLIANT
        elif code == 4:
            # reported, not acted on: the spring's hard stop is the actuator's designed end
            # (the joint then holds rigidly); giving way in torque mode needs the internal
            # gear (~0.7 kg·m^2) to follow the link, which it cannot under a patient's push:
            # the spring slammed into its stop (campaign: 614 N at the forearm cuff against
            # 582 N unsupervised under the 100 N·m push on assist-reaching), and under a held
            # allocation it raised the upper-arm cuff's force (8.5 N against 7.0 N)
            self._event(sim, t, sim.exo.joint_names[joint], name, "report", float(s["value"]))
            return
        else:
            reaction = _COMPLIANT
        self._latch(sim, joint, reaction)
        label = REACTIONS[reaction]
        if reaction == _RAMP and int(j["hold_currents"]) != 0:
            label = "hold_currents"
        self._event(sim, t, sim.exo.joint_names[joint], name, label, float(s["value"]))

    def _latch(self, sim: Simulator, joint: int, reaction: int) -> None:
        s, j = self.supervised[joint], sim.joints[joint]
        if s["reaction"] in (_RAMP, _ESTIMATE) and reaction != _RAMP:
            return  # a ramp is final; a joint on its motor-side estimate stays on it
        s["reaction"] = reaction
        s["hold_q"] = float(s["q_tach"]) if reaction != _YIELD else float(self._last_q_eq[joint])
        if reaction == _ESTIMATE:
            j["substitute_output"] = 1
        if reaction == _RAMP:
            if float(j["stiffness"]) >= self.settings.drive_stiffness:
                # a joint driving the patient carries the arm: its drivers get the last
                # currents from before the faulty reading (the PI has computed from it since),
                # open loop; dropping them let the arm fall about it while the stopped joints
                # held (campaign, passive-rom on the misaligned arm: 26 N at the upper-arm
                # cuff against 24 N without the fault)
                j["held_current_1"], j["held_current_2"] = self._trusted_currents[joint]
                j["hold_currents"] = 1
            else:
                # one the patient leads goes passive: its currents ramp to zero (held open
                # loop on assist-reaching's soft springs they threw the arm: 68 N at the
                # forearm cuff against 20 N ramped)
                self._ramps.append((joint, sim.t))
        self.active = True

    def _event(
        self,
        sim: Simulator,
        t: float,
        joint: str | None,
        check_name: str,
        reaction: str,
        value: float,
    ) -> None:
        sim.events.append(
            SafetyEvent(
                "detected", joint, t, {"check": check_name, "reaction": reaction, "value": value}
            )
        )


__all__ = [
    "CHECKS",
    "REACTIONS",
    "SUPERVISED_ARM",
    "SUPERVISED_JOINT",
    "Supervisor",
    "SupervisorSettings",
    "check",
    "cuff_dtype",
    "enforce",
]
