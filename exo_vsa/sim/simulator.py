"""The closed-loop multi-joint simulator: exo + arm, DSO-VSAs, allocator, cascade PIs.

One tick (period ``dt``, default 1 ms), :meth:`Simulator.step`:

1. Allocate (at the allocator rate, default 100 Hz): :meth:`Task.target` -> allocator -> each
   joint's stiffness and feed-forward bound, held until the next solve.
2. Task: every tick :meth:`Task.command` -> ``(q_eq, tau_ff)``, the references, and the
   patient's joint torques.
3. Sense and control (compiled, :func:`exo_vsa.sim.kernel.control`): each actuator's two motor
   encoders and the output encoder, quantised; each joint's cascade PI renders the allocated
   stiffness through the equilibrium (reference section 4) -> motor currents; the actuators'
   state derivatives; the range-of-motion stops. Then the task's external wrench, ``J^T F``.
4. Spring solve: Pinocchio's forward dynamics (``aba``) of exo + arm under the other torques
   and the implicit spring torques (:func:`~exo_vsa.sim.kernel.spring_solve`, below).
5. Integrate and record: the links' explicit midpoint (a second ``aba``), the actuators'
   semi-implicit Euler step, this tick's log row (:mod:`exo_vsa.sim.recorder`).

Integration (implicit midpoint in the springs). The spring between link ``q_i`` and internal
gear ``theta_i`` reaches 39,000 N·m/rad near the rigid end (1e5 in rigid mode), against link
inertias of ~0.15-0.6 kg·m^2 and an internal-gear inertia of ~0.7 kg·m^2: beyond what an
explicit 1 ms step can carry. The simulator treats each spring torque implicitly, linearised with
:meth:`DSOVSA.spring_gradient` (stiffness k, damping c, hard-stop contact included), by the
implicit midpoint rule: the torque acting over the step is the spring's at the step's midpoint,

    s = -k d - (h k / 2 + c) w_mid,    w_mid = (w + w+) / 2,    w = v_i - thetadot_i,

(``-k d`` the elastic torque at the start; ``d`` the deflection), with the link accelerations
``M^-1 (tau_other + s)`` (Pinocchio ``aba`` and ``computeMinverse``) and the actuators'
``e - a_pp s``. Eliminating the rates leaves one n x n symmetric positive definite system per
tick, ``((h D / 2)^-1 + M^-1_aa + A) s = (h D / 2)^-1 r`` with ``D = h k / 2 + c``. For the
linear spring this is the trapezoidal rule: second order, stable at any stiffness (the rigid mode
included) and without numerical damping (the linearly implicit Euler step it replaces damped a
165 N·m/rad spring by 15.7 % of its energy a second and a 3000 N·m/rad one by 94 %,
``tests/test_sim.py`` measures the new figures). The links are then advanced by the explicit
midpoint rule (second order, one more ``aba``) under the other torques and the spring torque
``s``; the actuators' rates under the same ``s`` and their positions by the trapezoidal rule,
so the deflection moves with ``w_mid``. With the actuators removed this is plain explicit
midpoint: energy and trajectory converge as h^2.

Control and integration rates. ``SimSettings.control_period`` (1 ms, the hardware's 1 kHz) is
the cascade PIs' and the task commands' period; ``SimSettings.dt`` the integration step, an
integer fraction of it: the currents are held between control ticks (zero-order hold), so a
time-step study does not change the controller.

Range-of-motion stops: the URDF's joint limits are the exoskeleton's mechanical stops, stiff
damped contacts on the link (explicit; ``SimSettings.limit_stiffness``), logged when touched.

Cuffs (issue 14). When the exoskeleton carries the patient's arm (``exo.coupling``), the
simulator integrates the physical model: exoskeleton and arm as two chains of one Pinocchio
model (:mod:`exo_vsa.robot.coupling`), joined at the two cuffs by 6-D spring-dampers
(:mod:`exo_vsa.sim.cuffs`; explicit, at the start of the tick and again at its midpoint, the
stability argument is that module's docstring). The tasks, the allocator and the task's wrench
see the exoskeleton's joints (their ``q``, ``v``: the controller's model ``exo.model``); the
patient model sees and acts on the arm's joints. ``SimSettings.cuffs = False`` keeps the
welded arm (the model before issue 14).

Output rate: the controllers get the quantised output angle and the true output rate (a
tachometer or a well-filtered encoder difference); documented simplification.
"""

from __future__ import annotations

import gc
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from exo_vsa._numba import records
from exo_vsa.actuator import CascadeGains, DynamicsParams, laws
from exo_vsa.actuator import kernels as actuator_kernels
from exo_vsa.allocation import Allocation, AllocatorSettings, ImpedanceAllocator
from exo_vsa.exceptions import ExoVsaError, ParameterError, SimulationError
from exo_vsa.patients import PatientModel, check_patient_model
from exo_vsa.safety.events import SafetyEvent
from exo_vsa.safety.faults import Fault, FaultSchedule
from exo_vsa.safety.supervisor import Supervisor, SupervisorSettings
from exo_vsa.sim import kernel
from exo_vsa.sim.bank import ActuatorBank
from exo_vsa.sim.cuffs import CuffBank, CuffLimits, CuffParams
from exo_vsa.sim.impedance import RenderedImpedance
from exo_vsa.sim.log import SimLog
from exo_vsa.sim.metrics import finish_log
from exo_vsa.sim.recorder import Recorder
from exo_vsa.sim.save import run_and_save
from exo_vsa.tasks import Task
from exo_vsa.validation import check_finite_fields

if TYPE_CHECKING:
    from exo_vsa.robot import ExoModel


@dataclass(frozen=True)
class SimSettings:
    """Simulator parameters (SI).

    Attributes:
        dt: Integration step [s]. Default 1 ms; an integer fraction of ``control_period``.
        control_period: Period of the cascade PIs and the task commands [s]. Default 1 ms
            (the hardware's 1 kHz, reference section 4).
        allocator_rate: Allocator solves per second [Hz]. Default 100 Hz: the pivot moves at
            most 73 mm/s, 0.73 mm per 10 ms, so the stiffness cannot change much faster; the
            torque path still runs every tick (``tests/test_sim.py`` compares with 1 kHz).
        initial_pivot: Pivot of every actuator (and the allocator's assumption) at t = 0 [m].
            Default 45 mm (165 N·m/rad, 22 N·m envelope): holds the arm's weight from the start.
        output_encoder_resolution: Output encoder [rad/pulse]; default 14 bit per turn (0.022
            deg), the class of a magnetic absolute encoder on an exoskeleton joint (the paper
            gives no output encoder resolution).
        motor_encoder_resolution: Motor encoders [rad/pulse]; None = each actuator's
            ``encoder_resolution`` (0.088 deg, the paper).
        limit_stiffness: Range-of-motion stop contact stiffness [N·m/rad]. Default 1000: a padded
            (elastomer) mechanical stop, 1 N·m per 0.06 deg; explicit at 1 ms it stays well
            inside stability for the exo's link inertias (>= 0.15 kg·m^2: omega h = 0.08).
        limit_damping: Its damping [N·m·s/rad] (only while in contact). Default 5: about 0.2
            of critical damping on a 0.15 kg·m^2 link (a bumper's restitution, chosen).
        actuators: False removes the actuators (zero torque on the links): passive physics.
        controlled: False leaves the motors unpowered (zero currents; the actuators are
            passive springs and inertias): energy tests of the integrator.
        limits: False removes the range-of-motion stops (passive-physics tests).
        realtime: Pace the run to wall-clock time (sleeping between ticks when ahead), e.g.
            to watch it in a live viewer: the viewer's drawing thread gets the interpreter
            while the loop sleeps. Default False: as fast as possible.
        max_speed: A link or internal-gear rate beyond this [rad/s] is a divergence. Default
            200: 44 times the actuator's nominal output speed (4.5 rad/s), unreachable by the
            physical system.
        progress: Show a progress bar; None = only when stderr is a terminal.
        pause_gc: Pause Python's cyclic garbage collector during :meth:`Simulator.run` (and
            restore it after): the loop makes no reference cycles (5-15 objects collected in a
            10 s run), and the collector's passes over the process's objects cost 5-10 % of
            the mean tick and most of its p99 (measured, 10 s assist-reaching). Reference
            counting still frees everything else. Default True.
        velocity_cutoff: Cut-off of the first-order filter on the output encoders' difference
            that the rendered damping reads [Hz]. Default 40 Hz: the 14-bit encoder's 0.38 rad/s
            steps at 1 kHz are smoothed to about 0.1 rad/s while the lag (4 ms) stays a small
            phase at the link modes the motors can damp (below ~10 Hz).
        measured_pivots: Hand the allocator the pivots the motor encoders measure (its
            linearisation point, rate and envelope bounds); False: its own last command.
        rendered_damping: Render the targets' damping through the motors (False: the springs
            alone, for comparisons; a hybrid field's active stiffness is still rendered).
            With ``cuffs`` each joint's damping is capped by its exoskeleton link's own
            inertia (:func:`~exo_vsa.allocation.damping.cap_damping`).
        cuffs: True (default): the arm is its own chain, strapped to the exoskeleton by
            compliant cuffs, when the model has one (``exo.coupling``); False: the arm welded
            to the exoskeleton (the rigid model).
        cuff: The cuffs' stiffness and damping (:class:`~exo_vsa.sim.cuffs.CuffParams`).
        cuff_limits: Body-region force limits the metrics check the cuff forces against
            (:class:`~exo_vsa.sim.cuffs.CuffLimits`: ISO/TS 15066 by default).
    """

    dt: float = 1e-3
    control_period: float = 1e-3
    allocator_rate: float = 100.0
    initial_pivot: float = 0.045
    output_encoder_resolution: float = 2.0 * math.pi / 2**14
    motor_encoder_resolution: float | None = None
    limit_stiffness: float = 1000.0
    limit_damping: float = 5.0
    actuators: bool = True
    controlled: bool = True
    limits: bool = True
    realtime: bool = False
    max_speed: float = 200.0
    progress: bool | None = None
    pause_gc: bool = True
    velocity_cutoff: float = 40.0
    measured_pivots: bool = True
    rendered_damping: bool = True
    cuffs: bool = True
    cuff: CuffParams = CuffParams()
    cuff_limits: CuffLimits = CuffLimits()

    def __post_init__(self) -> None:
        positive = (
            "dt",
            "control_period",
            "allocator_rate",
            "initial_pivot",
            "max_speed",
            "velocity_cutoff",
        )
        others = ("output_encoder_resolution", "limit_stiffness", "limit_damping")
        check_finite_fields(self, 0.0, positive + others, positive=positive)
        if self.motor_encoder_resolution is not None:
            check_finite_fields(self, 0.0, ("motor_encoder_resolution",))
        ratio = self.control_period / self.dt
        if not (ratio >= 1.0 - 1e-6 and abs(ratio - round(ratio)) < 1e-6 * ratio):
            raise ParameterError(
                "control_period", self.control_period, f"an integer multiple of dt = {self.dt} s"
            )
        if self.allocator_rate * self.control_period > 1.0 + 1e-12:
            raise ParameterError(
                "allocator_rate",
                self.allocator_rate,
                f"<= 1/control_period = {1.0 / self.control_period} Hz",
            )


STAGES = ("allocator", "task", "control", "dynamics")


class StageTimer:
    """Wall time per stage of the tick [s], accumulated over the run (bookkeeping only).

    Attributes:
        totals: Seconds spent in each of :data:`STAGES`.
        tick: Wall time of the last tick [s].
    """

    __slots__ = ("_last", "_start", "tick", "totals")

    def __init__(self) -> None:
        self.totals = [0.0] * len(STAGES)
        self._start = self._last = self.tick = 0.0

    def start(self) -> None:
        """Mark the start of a tick."""
        self._start = self._last = time.perf_counter()

    def lap(self, stage: int) -> None:
        """Charge the time since the last mark to ``stage``."""
        now = time.perf_counter()
        self.totals[stage] += now - self._last
        self._last = now
        self.tick = now - self._start


class Simulator:
    """Step-by-step closed-loop simulation of an exoskeleton with DSO-VSAs.

    Args:
        exo: The exoskeleton model (any fixed-base serial arm from :func:`load_exoskeleton`).
        task: The task (therapy mode).
        patient: The patient model; default: ``task.patient()``.
        settings: Simulator parameters.
        allocator_settings: Allocator parameters (its period follows ``allocator_rate``, its
            initial pivot ``initial_pivot``).
        dynamics: Actuator dynamics parameters (motors, inertias, contacts), for every joint.
        duration: Planned duration [s] (sizes the log; :meth:`step` may go beyond it, the log
            grows).
        on_tick: Optional callback ``f(t, q, extras)`` after every tick (a viewer subscribes
            here; it should return quickly).
        gains: Cascade PI gains for every joint (their ``rate`` is set to
            ``1 / control_period``); default :class:`~exo_vsa.actuator.CascadeGains`.
        faults: Scheduled faults to inject (:mod:`exo_vsa.safety.faults`); None: none.
        supervisor: Safety supervisor settings (:mod:`exo_vsa.safety.supervisor`); None: no
            supervisor (the default).

    Attributes:
        bank: The actuators and their controllers (:class:`~exo_vsa.sim.bank.ActuatorBank`).
        joints: Per-joint records (:data:`exo_vsa.sim.kernel.JOINT`).
        links: The links' workspace record (``q, v`` advance in place).
        recorder: The log buffer (:class:`~exo_vsa.sim.recorder.Recorder`).
        timer: Wall time per stage (:class:`StageTimer`).
        events: The run's safety events (:class:`~exo_vsa.safety.events.SafetyEvent`: faults
            starting and ending, supervisor detections), in time order.
        allocator_blocked: No allocator solve returns while True (an injected timeout).
    """

    def __init__(
        self,
        exo: ExoModel,
        task: Task,
        patient: PatientModel | None = None,
        settings: SimSettings | None = None,
        allocator_settings: AllocatorSettings | None = None,
        dynamics: DynamicsParams | None = None,
        duration: float = 10.0,
        on_tick: Callable[[float, np.ndarray, dict[str, Any]], object] | None = None,
        gains: CascadeGains | None = None,
        faults: Sequence[Fault] | None = None,
        supervisor: SupervisorSettings | None = None,
    ) -> None:
        if not (math.isfinite(duration) and duration > 0.0):
            raise ParameterError("duration", duration, "a finite value > 0 s")
        started = time.perf_counter()
        self.exo, self.task = exo, task
        self.settings = s = settings or SimSettings()
        self.on_tick = on_tick
        self.coupling = exo.coupling if s.cuffs else None
        model = exo.model if self.coupling is None else self.coupling.model
        if model.nq != model.nv:
            raise ParameterError(
                "model",
                f"nq = {model.nq}, nv = {model.nv}",
                "a chain with nq == nv (revolute or "
                "prismatic joints, no free-flyer, spherical or continuous joints)",
            )
        for p in exo.actuator_params:
            if not s.initial_pivot < p.stroke:
                raise ParameterError(
                    "initial_pivot", s.initial_pivot, f"< the stroke {p.stroke} m (the rigid end)"
                )
        self.model, self.data = model, model.createData()
        self.n, self.dt, self.duration = len(exo.joint_names), s.dt, duration
        q0 = np.array(task.setup(exo, duration, s.dt), dtype=float)
        if q0.shape != (exo.model.nq,) or not np.isfinite(q0).all():
            raise ParameterError("initial q", q0, f"({exo.model.nq},) finite angles [rad]")
        self.patient = check_patient_model(patient) if patient is not None else task.patient()
        self.patient.reset(exo)
        period = 1.0 / s.allocator_rate
        base = allocator_settings or AllocatorSettings()
        self.allocator = ImpedanceAllocator(
            exo, replace(base, period=period, initial_pivot=s.initial_pivot)
        )
        self.allocate_every = max(1, round(period / s.dt))
        self.control_every = round(s.control_period / s.dt)
        self.dynamics = dynamics or DynamicsParams()
        self.gains = replace(gains or CascadeGains(), rate=1.0 / s.control_period)
        self.bank = ActuatorBank(exo.actuator_params, self.dynamics, self.gains)
        self._index_state()
        self.joints = self._joint_records()
        self.kernel_settings = _settings_record(s)
        self.links = links = records(kernel.links_dtype(model.nv, self.n))
        self._q, self._v, self._tau, self._q_mid, self._v_mid = (
            links[name][0] for name in ("q", "v", "tau", "q_mid", "v_mid")
        )
        self._set_q0(q0)
        self.t, self.tick = 0.0, 0
        self.allocation: Allocation | None = None
        self.recorder = Recorder(self.n, model.nv, math.ceil(duration / s.dt))
        self.failures = self.rejected_targets = 0
        self.impedance = RenderedImpedance(
            exo,
            s.output_encoder_resolution,
            s.control_period,
            s.velocity_cutoff,
            self.coupling,
            s.cuff,
        )
        self._pivots = np.empty(self.n)
        self._rendered = np.zeros(self.n)
        self.timer = StageTimer()
        self._held: tuple[Any, Any] | None = None
        self._dof_names = _dof_names(model)
        self.cuffs: CuffBank | None = None
        if self.coupling is not None:
            c = self.coupling
            self.cuffs = CuffBank(model, c.exo_frames, c.arm_frames, s.cuff)
            self._settle_arm()
        self._split_state()
        self.events: list[SafetyEvent] = []
        self.allocator_blocked = False
        self.faults = FaultSchedule(faults, exo.joint_names, s.dt) if faults else None
        self._start_in_equilibrium()
        self.supervisor = Supervisor(self, supervisor) if supervisor is not None else None
        #: Wall time of the construction [s] (the task's set-up, e.g. its IK reference).
        self.setup_time = time.perf_counter() - started
        #: Wall time of tick 0 [s]: it compiles (or loads from the cache) every kernel and
        #: runs the first allocator solve; ``real_time_factor`` leaves it out.
        self.first_tick_time: float | None = None

    # ------------------------------------------------------------------------------ state
    @property
    def q(self) -> np.ndarray:
        """Configuration of the exoskeleton's model ``exo.model`` [rad] (a copy; with cuffs,
        the exoskeleton's joints of the integrated model, the arm's are :attr:`arm_q`)."""
        return self._q.copy() if self.coupling is None else self._q[self._exo_q]

    @property
    def v(self) -> np.ndarray:
        """Velocity of the exoskeleton's model [rad/s] (a copy, as :attr:`q`)."""
        return self._v.copy() if self.coupling is None else self._v[self._exo_v]

    @property
    def arm_q(self) -> np.ndarray | None:
        """The arm's joint angles [rad] (its own chain; None when welded)."""
        return None if self._arm_q is None else self._q[self._arm_q]

    @property
    def arm_v(self) -> np.ndarray | None:
        """The arm's joint rates [rad/s] (None when welded)."""
        return None if self._arm_v is None else self._v[self._arm_v]

    @property
    def stiffness(self) -> list[float]:
        """Stiffness each joint renders until the next solve [N·m/rad] (before the first: the
        stiffness at ``initial_pivot``). Assignable (one value >= 0 per joint)."""
        return self.joints["stiffness"].tolist()  # type: ignore[no-any-return]

    @stiffness.setter
    def stiffness(self, values: Any) -> None:
        self.joints["stiffness"] = self._per_joint("stiffness", values, "N·m/rad")

    @property
    def torque_limit(self) -> list[float]:
        """Torque each joint may be commanded until the next solve [N·m] (before the first:
        the nominal torque). Assignable (one value >= 0 per joint)."""
        return self.joints["torque_limit"].tolist()  # type: ignore[no-any-return]

    @torque_limit.setter
    def torque_limit(self, values: Any) -> None:
        self.joints["torque_limit"] = self._per_joint("torque_limit", values, "N·m")

    def _per_joint(self, name: str, values: Any, unit: str) -> np.ndarray:
        array = np.asarray(values, dtype=float)
        if array.shape != (self.n,) or not (array >= 0.0).all():  # NaN fails too
            raise ParameterError(name, values, f"{self.n} values >= 0 [{unit}] (inf allowed)")
        return array

    # ------------------------------------------------------------------------------ setup
    def _index_state(self) -> None:
        """Where the exoskeleton's joints (the tasks' state) and the arm's (the patient's) sit
        in the integrated model's ``q`` and ``v``."""
        exo, c = self.exo, self.coupling
        self._exo_q = np.array(exo.q_indices if c is None else c.exo_q, dtype=int)
        self._exo_v = np.array(exo.v_indices if c is None else c.exo_v, dtype=int)
        self._arm_q = None if c is None else np.array(c.arm_q, dtype=int)
        self._arm_v = None if c is None else np.array(c.arm_v, dtype=int)
        self._v_index = self._exo_v

    def _set_q0(self, q0: np.ndarray) -> None:
        """The task's initial posture on the exoskeleton, and on the arm the same angles."""
        if self.coupling is None:
            self._q[:] = q0
        else:
            self._q[:] = self.coupling.full_q(q0)

    def _split_state(self) -> None:
        """This tick's state as the tasks see it (the exoskeleton's joints: the controller's
        model) and as the patient model sees it (the arm's joints)."""
        if self.coupling is None:
            self._task_q, self._task_v = self._q, self._v
            self._patient_q, self._patient_v = self._q, self._v
            return
        self._task_q, self._task_v = self._q[self._exo_q], self._v[self._exo_v]
        self._patient_q, self._patient_v = self._q[self._arm_q], self._v[self._arm_v]

    def _settle_arm(self, iterations: int = 8) -> None:
        """Start the arm at rest in its cuffs: Newton's method on the arm's joints for
        ``tau_cuffs + tau_patient - g = 0`` with the exoskeleton held at the task's posture
        (finite-difference Jacobian; the patient's torques at t = 0 and rest). Without it every
        run would start with the arm dropping into the cuffs by its weight over the cuff
        stiffness (about 5 mm), or jumping when the patient's muscles switch on."""
        if self.cuffs is None or self._arm_q is None or self._arm_v is None:
            return
        model, data, cuffs = self.model, self.data, self.cuffs
        arm_q, arm_v = self._arm_q, self._arm_v
        zero_v = np.zeros(model.nv)

        zero_arm = np.zeros(len(arm_v))

        def residual(q: np.ndarray) -> np.ndarray:
            gravity = pin.computeGeneralizedGravity(model, data, q)
            patient = np.asarray(self.patient.torque(0.0, q[arm_q], zero_arm), dtype=float)
            return np.asarray((cuffs.evaluate(q, zero_v) - gravity)[arm_v] + patient)

        q = self._q.copy()
        step = 1e-6
        for _ in range(iterations):
            r = residual(q)
            if float(np.abs(r).max()) < 1e-9:
                break
            jac = np.empty((len(arm_q), len(arm_q)))
            for col, index in enumerate(arm_q):
                probe = q.copy()
                probe[index] += step
                jac[:, col] = (residual(probe) - r) / step
            q[arm_q] -= np.linalg.solve(jac, r)
        self._q[:] = q

    def _joint_records(self) -> Any:
        """Per-joint indices, encoder resolution, stops, and the allocation before the first
        solve (the stiffness at ``initial_pivot``, the nominal torque)."""
        s, exo = self.settings, self.exo
        joints = records(kernel.JOINT, self.n)
        for i, p in enumerate(exo.actuator_params):
            j = joints[i]
            j["q_index"], j["v_index"] = self._exo_q[i], self._exo_v[i]
            # the patient's torque acts on the arm's twin joint (the same joint when welded)
            j["patient_index"] = self._exo_v[i] if self._arm_v is None else self._arm_v[i]
            resolution = s.motor_encoder_resolution
            j["encoder_resolution"] = p.encoder_resolution if resolution is None else resolution
            j["lower"], j["upper"] = float(exo.lower[i]), float(exo.upper[i])
            j["stiffness"] = laws.stiffness(self.bank.actuators[i], s.initial_pivot)
            j["torque_limit"] = p.nominal_torque
        return joints

    def _start_in_equilibrium(self) -> None:
        """Pivots at ``initial_pivot``; internal gears deflected to hold the task's feed-forward
        torque at t = 0 and the motors already carrying it, the pivot's back-drive included
        (:func:`exo_vsa.actuator.kernels.holding_state`): the run starts in static
        equilibrium."""
        _, torque = self.task.command(0.0, self._task_q, self._task_v)
        for i in range(self.n):
            a = self.bank.actuators[i]
            theta_pivot = laws.angle_of_pivot(a, self.settings.initial_pivot)
            theta_pos = float(self._q[self._exo_q[i]])
            if self.settings.actuators:
                theta_pos, current_1, current_2 = actuator_kernels.holding_state(
                    a, float(torque[i]), theta_pos, theta_pivot
                )
                self.bank.preload(i, current_1, current_2)
            self.bank.set_plant_state(i, [theta_pos, theta_pivot, 0.0, 0.0])

    # ------------------------------------------------------------------------------ one tick
    def step(self) -> None:
        """Advance by one tick: allocate (at its rate), task, sense and control, spring solve,
        integrate, record (the module docstring's tick).

        Raises:
            SimulationError: On a NaN or a divergence (naming the joint and the time); the
                log up to the previous tick is kept (:meth:`log`).
        """
        timer, recorder = self.timer, self.recorder
        timer.start()
        k, t = self.tick, self.t
        row = recorder.slot(k)
        self._split_state()
        if k % self.allocate_every == 0 and not self.allocator_blocked:
            self._allocate(t, row)
        timer.lap(0)
        sense = k % self.control_every == 0
        q_eq, torque_ff, patient = self._commands(t, row, sense)
        q_eq, torque_ff = self._render(t, q_eq, torque_ff, row, sense)
        if self.faults is not None:
            q_eq, torque_ff, patient = self.faults.apply(self, t, q_eq, torque_ff, patient)
        if self.supervisor is not None:
            q_eq, torque_ff = self.supervisor.supervise(self, t, q_eq, torque_ff)
        timer.lap(1)
        bad_patient = kernel.control(
            self.bank.arrays,
            self.joints,
            self.links,
            q_eq,
            torque_ff,
            patient,
            self.kernel_settings,
            recorder.rows,
            row,
            sense,
        )
        if bad_patient >= 0:
            self._patient_fault(bad_patient, t, patient)
        self._external_wrench(t, row)
        self._cuff_forces(row)
        timer.lap(2)
        self._integrate(t, row)
        timer.lap(3)
        recorder.columns["tick_time"][row] = timer.tick
        if k == 0:
            self.first_tick_time = timer.tick
        self.tick, self.t = k + 1, (k + 1) * self.dt
        if self.on_tick is not None:
            self._notify(self.on_tick)

    def _allocate(self, t: float, row: int) -> None:
        """One allocator solve; an invalid task target is held and recorded, never raised."""
        pivots = None
        if self.settings.measured_pivots and self.settings.actuators:
            kernel.measured_pivots(self.bank.arrays, self.joints, self._pivots)
            pivots = self._pivots
        try:
            target = self.task.target(t, self._task_q, self._task_v)
            allocation = self.allocator.solve(self._task_q, target, pivots)
        except ExoVsaError:
            self.rejected_targets += 1
            self.recorder.columns["allocator_status"][row] = 0.0
            return
        self.allocation = allocation
        self.joints["stiffness"] = allocation.stiffness
        self.joints["torque_limit"] = self.allocator.torque_limit(allocation)
        self.failures += int(allocation.fallback)
        columns = self.recorder.columns
        columns["allocator_status"][row] = 0.0 if allocation.fallback else 1.0
        columns["allocator_time"][row] = allocation.solve_time
        columns["cartesian_stiffness"][row] = allocation.cartesian_stiffness
        columns["target_stiffness"][row] = target.cartesian_stiffness
        if self.settings.rendered_damping:
            self.impedance.update(self._task_q, target, allocation)
        else:
            self.impedance.update(self._task_q, replace(target, damping_ratio=0.0), allocation)
        columns["active_stiffness"][row] = self.impedance.active_stiffness  # as rendered

    def _render(
        self, t: float, q_eq: np.ndarray, torque_ff: np.ndarray, row: int, sense: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """The task's equilibrium and feed-forward plus what the motors render on top of the
        springs (damping relative to the task's equilibrium rate, active stiffness;
        :mod:`exo_vsa.sim.impedance`), new on control ticks, held between; the kernel bounds
        the feed-forward by the allocated envelope (``torque_cut``). The rendered torque
        logged includes the softening's equilibrium shift (times the allocated stiffness)."""
        impedance = self.impedance
        if sense and self.settings.actuators and self.settings.controlled:
            rate = self.task.equilibrium_rate(t)
            self._rendered = impedance.torque(self._task_q, q_eq, rate)
        columns = self.recorder.columns
        if not impedance.shifting:  # no active stiffness: the springs' equilibrium unshifted
            columns["rendered_torque"][row] = self._rendered
            return q_eq.copy(), torque_ff + self._rendered  # copies: the supervisor edits them
        shift = impedance.equilibrium_shift
        columns["rendered_torque"][row] = self._rendered + impedance.spring_stiffness * shift
        return q_eq + shift, torque_ff + self._rendered

    def _commands(
        self, t: float, row: int, sense: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The task's ``(q_eq, tau_ff)`` (on control ticks; held in between), its references
        (recorded) and the patient's torques, checked before the compiled loop reads them (it
        does not bounds-check)."""
        q, v = self._task_q, self._task_v
        if sense or self._held is None:
            self._held = self.task.command(t, q, v)
        q_eq, torque_ff = self._held
        q_ref, hand_ref = self.task.reference(t)
        if q_ref is not None:
            self.recorder.columns["q_ref"][row] = q_ref
        if hand_ref is not None:
            self.recorder.columns["hand_ref"][row] = hand_ref
        patient = self.patient.torque(t, self._patient_q, self._patient_v)
        inputs = (
            np.asarray(q_eq, dtype=float),
            np.asarray(torque_ff, dtype=float),
            np.asarray(patient, dtype=float),
        )
        shape = (self.n,)
        if inputs[0].shape != shape or inputs[1].shape != shape or inputs[2].shape != shape:
            for name, value in zip(("q_eq", "tau_ff", "patient"), inputs, strict=True):
                if value.shape != shape:
                    raise ParameterError(name, value.shape, f"shape {shape}, one per joint")
        return inputs

    def _external_wrench(self, t: float, row: int) -> None:
        """The task's wrench at the hand as joint torques ``J^T F`` (added to the others).

        With cuffs it acts on the patient's hand (the arm chain's ``arm_hand`` frame: a push on
        the hand, an object held) and ``external_torque`` is its torque on the arm's joints;
        welded, on the combined model's hand frame."""
        wrench = self.task.external_wrench(t, self._task_q, self._task_v)
        if wrench is None:
            return
        c = self.coupling
        hand = self.exo.hand_frame_id if c is None else c.arm_hand_frame_id
        jac = pin.computeFrameJacobian(
            self.model, self.data, self._q, hand, pin.LOCAL_WORLD_ALIGNED
        )
        external = jac.T @ wrench
        self._tau += external
        on = self._v_index if self._arm_v is None else self._arm_v
        self.recorder.columns["external_torque"][row] = external[on]

    def _cuff_forces(self, row: int) -> None:
        """The cuffs' spring-damper torques at the start of the tick (added to the others) and
        their forces, moments and interaction torque on the arm's joints (recorded)."""
        cuffs = self.cuffs
        if cuffs is None or self._arm_v is None:
            return
        self._tau += cuffs.evaluate(self._q, self._v)
        columns = self.recorder.columns
        columns["cuff_force"][row] = cuffs.wrench[:, :3]
        columns["cuff_moment"][row] = cuffs.wrench[:, 3:]
        columns["cuff_joint_torque"][row] = cuffs.tau[self._arm_v]

    def _cuffs_at_midpoint(self) -> None:
        """Re-evaluate the cuffs at the step's midpoint (explicit midpoint: the second ``aba``
        sees them there)."""
        if self.cuffs is None:
            return
        self._tau -= self.cuffs.tau
        self._tau += self.cuffs.evaluate(self._q_mid, self._v_mid)

    def _integrate(self, t: float, row: int) -> None:
        """The implicit spring solve, the explicit midpoint of the links and the actuators'
        update (module docstring); checks for NaN and divergence."""
        model, data, h = self.model, self.data, self.dt
        springs = (self.bank.actuators, self.joints, self.links, self.kernel_settings)
        acc = pin.aba(model, data, self._q, self._v, self._tau)
        if self.settings.actuators:
            minv = pin.computeMinverse(model, data, self._q)
            self._check_springs(kernel.spring_solve(minv, acc, *springs), t)
            self._cuffs_at_midpoint()
            acc = pin.aba(model, data, self._q_mid, self._v_mid, self._tau)
            corrected, diverged = kernel.correct_and_advance(
                minv, acc, self.bank.arrays, *springs[1:], t, self.recorder.rows, row
            )
            self._check_springs(corrected, t)
        else:
            kernel.half_step(self.links, acc, self.kernel_settings)
            self._cuffs_at_midpoint()
            acc = pin.aba(model, data, self._q_mid, self._v_mid, self._tau)
            diverged = kernel.advance(
                self.bank.arrays,
                self.joints,
                self.links,
                acc,
                self.kernel_settings,
                t,
                self.recorder.rows,
                row,
            )
        if diverged >= 0:
            self._diverged(diverged, t + h)

    def _patient_fault(self, joint: int, t: float, patient: np.ndarray) -> None:
        name = self.exo.joint_names[joint]
        raise SimulationError(
            f"joint {name!r}: the patient model's torque is {float(patient[joint])!r} at "
            f"t = {t:.4f} s ({type(self.patient).__name__})",
            joint=name,
            time=t,
        )

    def _check_springs(self, failed: int, t: float) -> None:
        if failed >= 0:
            name = self.exo.joint_names[failed]
            raise SimulationError(
                f"joint {name!r}: the implicit spring solve is not positive definite "
                f"at t = {t:.4f} s (a NaN, or a spring without stiffness or damping)",
                joint=name,
                time=t,
            )

    def _diverged(self, index: int, t: float) -> None:
        if index < self.n:
            name, what = self.exo.joint_names[index], "actuator"
        else:
            name = self._dof_names[index - self.n]
            what = f"rate {float(self._v[index - self.n])!r} rad/s"
        raise SimulationError(
            f"joint {name!r} diverged at t = {t:.4f} s ({what}; limit "
            f"{self.settings.max_speed} rad/s)",
            joint=name,
            time=t,
        )

    def _notify(self, callback: Callable[[float, np.ndarray, dict[str, Any]], object]) -> None:
        """Hand the viewer the state (it should return quickly)."""
        actuated = self.settings.actuators
        springs = self.joints["spring"].tolist() if actuated else [0.0] * self.n
        extras: dict[str, Any] = {"stiffness": self.stiffness, "spring_torque": springs}
        if self.allocation is not None:
            extras["cartesian_stiffness"] = self.allocation.cartesian_stiffness
        callback(self.t, self.q, extras)

    # ------------------------------------------------------------------------------ running
    def run(self, duration: float | None = None) -> SimLog:
        """Step until ``duration`` [s] (default: the planned one); returns the log.

        Raises:
            SimulationError: On divergence; the partial log is on the exception as ``log``.
        """
        ticks = round((duration or self.duration) / self.dt) - self.tick
        show = self.settings.progress
        if show is None:
            show = sys.stderr.isatty()
        bar = _progress(ticks, show, self.task.name)
        pace = self.settings.realtime
        paused = self.settings.pause_gc and gc.isenabled()
        if paused:
            gc.disable()
        wall = started = time.perf_counter()
        t0 = self.t
        try:
            for j in range(ticks):
                self.step()
                if bar is not None and j % 100 == 99:
                    bar.update(100)
                if pace and j % 10 == 9:
                    ahead = (self.t - t0) - (time.perf_counter() - started)
                    if ahead > 0.0:
                        time.sleep(ahead)
        except SimulationError as error:
            error.log = self.log(time.perf_counter() - wall, str(error))  # type: ignore[attr-defined]
            raise
        finally:
            if paused:
                gc.enable()
            if bar is not None:
                bar.close()
        return self.log(time.perf_counter() - wall)

    def log(self, wall_time: float | None = None, error: str | None = None) -> SimLog:
        """The log of every tick so far, with derived arrays and metrics."""
        return finish_log(self, wall_time, error)


def _settings_record(s: SimSettings) -> Any:
    """The :data:`exo_vsa.sim.kernel.SETTINGS` record of the simulator's parameters (in a
    one-record array, the form the kernels take)."""
    array = records(kernel.SETTINGS)
    record = array[0]
    record["dt"] = s.dt
    record["output_resolution"] = s.output_encoder_resolution
    record["actuated"], record["limits"] = int(s.actuators), int(s.limits)
    record["controlled"] = int(s.controlled)
    record["limit_stiffness"], record["limit_damping"] = s.limit_stiffness, s.limit_damping
    record["max_speed"] = s.max_speed
    return array


def _dof_names(model: Any) -> list[str]:
    """Joint name of every velocity index."""
    names = [""] * model.nv
    for j in range(1, model.njoints):
        joint = model.joints[j]
        for d in range(joint.idx_v, joint.idx_v + joint.nv):
            names[d] = model.names[j]
    return names


def _progress(total: int, show: bool, name: str) -> Any:
    if not show or total < 1000:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=f"simulating {name}", unit="tick", leave=False)


def simulate(
    exo: ExoModel,
    task: Task,
    duration: float | None = None,
    patient: PatientModel | None = None,
    settings: SimSettings | None = None,
    allocator_settings: AllocatorSettings | None = None,
    out_dir: Any = None,
    on_tick: Callable[[float, np.ndarray, dict[str, Any]], object] | None = None,
    dynamics: DynamicsParams | None = None,
    gains: CascadeGains | None = None,
    faults: Sequence[Fault] | None = None,
    supervisor: SupervisorSettings | None = None,
) -> SimLog:
    """Run ``task`` on ``exo`` for ``duration`` [s] (default: the task's) and return the log.

    Args:
        exo: The ``ExoModel``.
        task: The task (therapy mode).
        duration: Simulated time [s]; default ``task.default_duration``.
        patient: Patient model; default ``task.patient()``.
        settings: Simulator parameters.
        allocator_settings: Allocator parameters.
        out_dir: If given, the log and metrics are saved there (``SimLog.save``).
        on_tick: Per-tick callback (e.g. a viewer), see :class:`Simulator`.
        dynamics: Actuator dynamics parameters (every joint).
        gains: Cascade PI gains (every joint; the rate follows ``control_period``).
        faults: Scheduled faults (:mod:`exo_vsa.safety.faults`).
        supervisor: Safety supervisor settings (:mod:`exo_vsa.safety.supervisor`); None: off.

    Raises:
        SimulationError: On divergence (the partial log is kept on the exception as ``log``).
    """
    duration = task.default_duration if duration is None else duration
    sim = Simulator(
        exo,
        task,
        patient,
        settings,
        allocator_settings,
        dynamics,
        duration=duration,
        on_tick=on_tick,
        gains=gains,
        faults=faults,
        supervisor=supervisor,
    )
    return run_and_save(sim, duration, out_dir)  # a diverged run saves its partial log too


__all__ = ["STAGES", "SimSettings", "Simulator", "StageTimer", "simulate"]
