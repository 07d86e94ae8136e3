"""The closed-loop multi-joint simulator: exo + arm, DSO-VSAs, allocator, cascade PIs.

One tick (period ``dt``, default 1 ms):

1. Sensors: each actuator's two motor encoders and the output encoder, quantised.
2. Task: at the allocator rate (default 100 Hz) :meth:`Task.target` -> allocator -> each
   joint's stiffness; every tick :meth:`Task.command` -> ``(q_eq, tau_ff)``.
3. Each joint's :class:`~exo_vsa.actuator.CascadePI` renders the allocated stiffness through
   the equilibrium (reference section 4) -> motor currents.
4. Dynamics: the actuators' state derivatives (:meth:`DSOVSA.derivative`) together with
   Pinocchio's forward dynamics (``aba``) of exo + arm under spring torques, patient torques,
   range-of-motion stops and external forces -> integration.

Integration (linearly implicit in the springs). The spring between link ``q_i`` and internal
gear ``theta_i`` reaches 39,000 N·m/rad near the rigid end (1e5 in rigid mode), against link
inertias of ~0.15-0.6 kg·m^2 and an internal-gear inertia of ~0.7 kg·m^2: beyond what an
explicit 1 ms step can carry. The simulator treats each spring torque implicitly, linearised with
:meth:`DSOVSA.spring_gradient` (stiffness k, damping c, hard-stop contact included), as one
step of semi-implicit Euler of links and actuators together:

    s+ = s0 - (h k + c) w+ + c w,    w = v_i - thetadot_i (relative rate),

with the link accelerations ``M^-1 (tau_other + s+)`` (Pinocchio ``aba`` and
``computeMinverse``) and the actuators' ``e - a_pp s+``. Eliminating the rates leaves one
n x n linear system per tick, ``(I + h D (M^-1 + A)) s+ = s0 + c w - D (w + h b)``. It is stable
at any stiffness (the rigid mode included) and first-order accurate in the spring; like any
implicit Euler step it adds numerical damping, about ``omega h / 2`` of critical (measured on
the default exo: 0.015 at 165 N·m/rad where the model's own is 0.006, 0.046 at 3000 N·m/rad
against 0.007), so spring oscillations decay faster here than on hardware. The links
are then advanced by the explicit midpoint rule (second order, one more ``aba``) under the
other torques and the spring torque held at ``s+``; the actuators by semi-implicit Euler with
the same ``s+``. With the actuators removed this is plain explicit midpoint: energy and
trajectory converge as h^2 (``tests/test_sim.py``).

Range-of-motion stops: the URDF's joint limits are the exoskeleton's mechanical stops, stiff
damped contacts on the link (explicit; ``SimSettings.limit_stiffness``), logged when touched.

Output rate: the controllers get the quantised output angle and the true output rate (a
tachometer or a well-filtered encoder difference); documented simplification.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from exo_vsa.actuator import DSOVSA, CascadeGains, CascadePI, DynamicsParams, dtm, vsm
from exo_vsa.allocation import Allocation, AllocatorSettings, ImpedanceAllocator
from exo_vsa.exceptions import ExoVsaError, ParameterError, SimulationError
from exo_vsa.patients import PatientModel
from exo_vsa.sim import kernel
from exo_vsa.sim.log import SimLog
from exo_vsa.tasks import Task


@dataclass(frozen=True)
class SimSettings:
    """Simulator parameters (SI).

    Attributes:
        dt: Control and integration period [s]. Default 1 ms (the cascade PI's 1 kHz).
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
        limits: False removes the range-of-motion stops (passive-physics tests).
        realtime: Pace the run to wall-clock time (sleeping between ticks when ahead), e.g.
            to watch it in a live viewer: the viewer's drawing thread gets the interpreter
            while the loop sleeps. Default False: as fast as possible.
        max_speed: A link or internal-gear rate beyond this [rad/s] is a divergence. Default
            200: 44 times the actuator's nominal output speed (4.5 rad/s), unreachable by the
            physical system.
        progress: Show a progress bar; None = only when stderr is a terminal.
    """

    dt: float = 1e-3
    allocator_rate: float = 100.0
    initial_pivot: float = 0.045
    output_encoder_resolution: float = 2.0 * math.pi / 2**14
    motor_encoder_resolution: float | None = None
    limit_stiffness: float = 1000.0
    limit_damping: float = 5.0
    actuators: bool = True
    limits: bool = True
    realtime: bool = False
    max_speed: float = 200.0
    progress: bool | None = None

    def __post_init__(self) -> None:
        for name in ("dt", "allocator_rate", "initial_pivot", "max_speed"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ParameterError(name, value, "a finite value > 0")
        for name in ("output_encoder_resolution", "limit_stiffness", "limit_damping"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ParameterError(name, value, "a finite value >= 0")
        if self.allocator_rate * self.dt > 1.0 + 1e-12:
            raise ParameterError(
                "allocator_rate", self.allocator_rate, f"<= 1/dt = {1.0 / self.dt} Hz"
            )


#: Log columns per actuated joint, in buffer order.
_JOINT_COLUMNS = (
    "q_eq",
    "torque_ff",
    "stiffness",
    "pivot",
    "deflection",
    "spring_torque",
    "patient_torque",
    "limit_torque",
    "current_1",
    "current_2",
    "motor_speed_1",
    "motor_speed_2",
    "hard_stop",
    "limit_contact",
    "envelope_cut",
    "rejected",
    "external_torque",
    "torque_cut",
)


class Simulator:
    """Step-by-step closed-loop simulation of an exoskeleton with DSO-VSAs.

    Args:
        exo: The ``ExoModel`` (any fixed-base serial arm from :func:`load_exoskeleton`).
        task: The task (therapy mode).
        patient: The patient model; default: ``task.patient()``.
        settings: Simulator parameters.
        allocator_settings: Allocator parameters (its period follows ``allocator_rate``).
        dynamics: Actuator dynamics parameters (motors, inertias, contacts), for every joint.
        duration: Planned duration [s] (sizes the log; :meth:`step` may go beyond it, the log
            grows).
        on_tick: Optional callback ``f(t, q, extras)`` after every tick (a viewer subscribes
            here; it should return quickly).
    """

    def __init__(
        self,
        exo: Any,
        task: Task,
        patient: PatientModel | None = None,
        settings: SimSettings | None = None,
        allocator_settings: AllocatorSettings | None = None,
        dynamics: DynamicsParams | None = None,
        duration: float = 10.0,
        on_tick: Callable[[float, np.ndarray, dict[str, Any]], object] | None = None,
    ) -> None:
        if not (math.isfinite(duration) and duration > 0.0):
            raise ParameterError("duration", duration, "a finite value > 0 s")
        self.exo, self.task = exo, task
        self.settings = s = settings or SimSettings()
        self.on_tick = on_tick
        model = exo.model
        if model.nq != model.nv:
            raise ParameterError(
                "model",
                f"nq = {model.nq}, nv = {model.nv}",
                "a chain with nq == nv (revolute or "
                "prismatic joints, no free-flyer, spherical or continuous joints)",
            )
        self.model, self.data = model, model.createData()
        self.n = len(exo.joint_names)
        self.v_idx = list(exo.v_indices)
        self.q_idx = list(exo.q_indices)
        self.dt = s.dt
        self.duration = duration
        q0 = np.array(task.setup(exo, duration, s.dt), dtype=float)
        if q0.shape != (model.nq,) or not np.isfinite(q0).all():
            raise ParameterError("initial q", q0, f"({model.nq},) finite angles [rad]")
        self.patient = patient if patient is not None else task.patient()
        self.patient.reset(exo)
        period = 1.0 / s.allocator_rate
        base = allocator_settings or AllocatorSettings()
        self.allocator = ImpedanceAllocator(
            exo,
            AllocatorSettings(
                **{**base.__dict__, "period": period, "initial_pivot": s.initial_pivot}
            ),
        )
        self.allocate_every = max(1, round(period / s.dt))
        self.dynamics = dynamics or DynamicsParams()
        self._actuators = [DSOVSA(p, self.dynamics) for p in exo.actuator_params]
        self.controllers = [
            CascadePI(p, self.dynamics, _gains_for(s.dt)) for p in exo.actuator_params
        ]
        self.lower = [float(x) for x in exo.lower]
        self.upper = [float(x) for x in exo.upper]
        self.q = q0
        self.v = np.zeros(model.nv)
        self.t = 0.0
        self.tick = 0
        self.allocation: Allocation | None = None
        self._init_actuators()
        self._bank()
        self._buffers(max(1, math.ceil(duration / s.dt)))
        self.failures = 0
        self.rejected_targets = 0
        self._dof_names = _dof_names(model)
        #: Accumulated wall time per stage [s]: allocator, task, control, dynamics, log.
        self.stage_time = [0.0] * 5

    @property
    def actuators(self) -> list[DSOVSA]:
        """The actuators, their ``state`` a snapshot of the last tick's (the compiled bank
        holds the state while running: assigning ``state`` here does not reach it)."""
        for act, state in zip(self._actuators, self._plant_s.tolist(), strict=True):
            act.state = state
        return self._actuators

    @property
    def stiffness(self) -> list[float]:
        """Stiffness each joint renders until the next solve [N·m/rad] (before the first: the
        stiffness at ``initial_pivot``). Assignable (one value >= 0 per joint)."""
        return self._joint[:, kernel.J_STIFFNESS].tolist()  # type: ignore[no-any-return]

    @stiffness.setter
    def stiffness(self, values: Any) -> None:
        self._joint[:, kernel.J_STIFFNESS] = self._per_joint("stiffness", values, "N·m/rad")

    @property
    def torque_limit(self) -> list[float]:
        """Torque each joint may be commanded until the next solve [N·m] (before the first:
        the nominal torque). Assignable (one value >= 0 per joint)."""
        return self._joint[:, kernel.J_TORQUE_LIMIT].tolist()  # type: ignore[no-any-return]

    @torque_limit.setter
    def torque_limit(self, values: Any) -> None:
        self._joint[:, kernel.J_TORQUE_LIMIT] = self._per_joint("torque_limit", values, "N·m")

    def _per_joint(self, name: str, values: Any, unit: str) -> np.ndarray:
        array = np.asarray(values, dtype=float)
        if array.shape != (self.n,) or not (array >= 0.0).all():  # NaN fails too
            raise ParameterError(name, values, f"{self.n} values >= 0 [{unit}] (inf allowed)")
        return array

    # ------------------------------------------------------------------------------ setup
    def _init_actuators(self) -> None:
        """Pivots at ``initial_pivot``; internal gears pre-deflected to hold the task's
        feed-forward torque at t = 0 (the run starts in static equilibrium)."""
        _, torque = self.task.command(0.0, self.q, self.v)
        for i, act in enumerate(self._actuators):
            p = act.params
            theta_pivot = float(vsm.angle_from_pivot(p, self.settings.initial_pivot))
            q_i = float(self.q[self.q_idx[i]])
            act.state = [q_i, theta_pivot, 0.0, 0.0]
            if self.settings.actuators:
                # torque on link = -k (q - theta_pos) = tau_ff  ->  theta_pos = q + tau_ff / k
                act.state[0] = q_i + float(torque[i]) / act.stiffness(act.state)
            self.controllers[i].reset()
            if self.settings.actuators:
                # motors already holding the load: ring carries alpha, sun (1 - alpha) of it
                ring, sun = dtm.torque_split(p, float(torque[i]))
                m1, m2 = act.dynamics.motor_1, act.dynamics.motor_2
                self.controllers[i].preload(
                    ring / p.ratio_ring / m1.torque_constant, sun / p.ratio_sun / m2.torque_constant
                )

    def _bank(self) -> None:
        """The compiled bank's arrays (:mod:`exo_vsa.sim.kernel`): the controllers' states
        become rows of one array (each controller keeps a view of its row)."""
        s, n, nv = self.settings, self.n, self.model.nv
        self._ctrl_c = np.array([c._c for c in self.controllers])
        self._ctrl_s = np.array([c._s for c in self.controllers])
        for i, controller in enumerate(self.controllers):
            controller._s = self._ctrl_s[i]
        self._plant_c = np.array([act._p for act in self._actuators])
        self._plant_s = np.array([act.state for act in self._actuators], dtype=float)
        joint = np.zeros((n, kernel.JOINT_COLUMNS))
        for i, p in enumerate(self.exo.actuator_params):
            resolution = s.motor_encoder_resolution
            joint[i, kernel.J_RESOLUTION] = (
                p.encoder_resolution if resolution is None else resolution
            )
        joint[:, kernel.J_LOWER] = self.lower
        joint[:, kernel.J_UPPER] = self.upper
        params = self.exo.actuator_params
        joint[:, kernel.J_STIFFNESS] = [vsm.stiffness(p, s.initial_pivot) for p in params]
        joint[:, kernel.J_TORQUE_LIMIT] = [p.nominal_torque for p in params]
        self._joint = joint
        self._index = np.array([self.exo.q_indices, self.exo.v_indices], dtype=np.int64).T.copy()
        sim = np.zeros(kernel.SIM_CONSTANTS)
        sim[kernel.SIM_OUTPUT_RESOLUTION] = s.output_encoder_resolution
        sim[kernel.SIM_ACTUATED] = float(s.actuators)
        sim[kernel.SIM_LIMITS] = float(s.limits)
        sim[kernel.SIM_LIMIT_STIFFNESS] = s.limit_stiffness
        sim[kernel.SIM_LIMIT_DAMPING] = s.limit_damping
        sim[kernel.SIM_MAX_SPEED] = s.max_speed
        self._sim_c = sim
        self._shape = (n,)
        self._tau = np.zeros(nv)
        self._matrix = np.zeros((n, n))
        self._q_mid, self._v_mid = np.zeros(nv), np.zeros(nv)

    def _buffers(self, ticks: int) -> None:
        n, nv = self.n, self.model.nv
        self._rows = np.empty((ticks, len(_JOINT_COLUMNS) * n))
        self._state = np.empty((ticks, 3 * nv + 1))  # t, q, v, a
        self._refs = np.full((ticks, n + 3), np.nan)
        self._alloc = np.full((ticks, 3), np.nan)  # status, time, tick wall time
        self._cartesian = np.full((ticks, 3, 3), np.nan)

    def _grow(self) -> None:
        for name in ("_rows", "_state", "_refs", "_alloc"):
            old = getattr(self, name)
            new = np.full((2 * len(old),) + old.shape[1:], np.nan)
            new[: len(old)] = old
            setattr(self, name, new)
        old = self._cartesian
        self._cartesian = np.full((2 * len(old), 3, 3), np.nan)
        self._cartesian[: len(old)] = old

    # ------------------------------------------------------------------------------ one tick
    def step(self) -> None:
        """Advance the simulation by one tick.

        Raises:
            SimulationError: On a NaN or a divergence (naming the joint and the time); the
                log up to the previous tick is kept (:meth:`log`).
        """
        clock = time.perf_counter
        start = clock()
        n, h = self.n, self.dt
        q, v, t, k = self.q, self.v, self.t, self.tick
        if k >= len(self._rows):
            self._grow()
        alloc_row = self._alloc[k]
        # -- allocator (at its rate)
        if k % self.allocate_every == 0:
            self._allocate(t, q, v, k, alloc_row)
        else:
            alloc_row[0] = -1.0
        t_alloc = clock()
        # -- task torque path (every tick)
        q_eq, torque_ff = self.task.command(t, q, v)
        q_ref, hand_ref = self.task.reference(t)
        refs = self._refs[k]
        if q_ref is not None:
            refs[:n] = q_ref
        if hand_ref is not None:
            refs[n:] = hand_ref
        patient = self.patient.torque(t, q, v)
        t_task = clock()
        # -- sensors, feed-forward bound, controllers, actuator derivatives, stops (compiled)
        model, data, joint, index, tau = self.model, self.data, self._joint, self._index, self._tau
        q_eq = np.asarray(q_eq, dtype=float)
        torque_ff = np.asarray(torque_ff, dtype=float)
        patient = np.asarray(patient, dtype=float)
        shape = self._shape
        if q_eq.shape != shape or torque_ff.shape != shape or patient.shape != shape:
            # the compiled loop does not bounds-check: refuse before it runs
            for name, value in (("q_eq", q_eq), ("tau_ff", torque_ff), ("patient", patient)):
                if value.shape != shape:
                    raise ParameterError(name, value.shape, f"shape {shape}, one per joint")
        row = self._rows[k]
        kernel.control(
            self._ctrl_c,
            self._ctrl_s,
            self._plant_c,
            self._plant_s,
            joint,
            q,
            v,
            q_eq,
            torque_ff,
            patient,
            index,
            self._sim_c,
            h,
            row,
            tau,
        )
        wrench = self.task.external_wrench(t, q, v)
        if wrench is not None:
            jac = pin.computeFrameJacobian(
                model, data, q, self.exo.hand_frame_id, pin.LOCAL_WORLD_ALIGNED
            )
            external = jac.T @ wrench
            tau += external
            row[kernel.R_EXTERNAL * n : (kernel.R_EXTERNAL + 1) * n] = external[index[:, 1]]
        t_control = clock()
        # -- links: explicit part, the implicit spring solve, explicit midpoint (docstring)
        acc = pin.aba(model, data, q, v, tau)
        q_mid, v_mid = self._q_mid, self._v_mid
        actuated = self.settings.actuators
        if actuated:
            minv = pin.computeMinverse(model, data, q)
            failed = kernel.spring_solve(
                minv, acc, self._plant_c, joint, index, h, tau, self._matrix, q, v, q_mid, v_mid
            )
            if failed >= 0:
                joint_name = self.exo.joint_names[failed]
                raise SimulationError(
                    f"joint {joint_name!r}: the implicit spring solve is not positive definite "
                    f"at t = {t:.4f} s (a NaN, or a spring without any damping)",
                    joint=joint_name,
                    time=t,
                )
        else:
            kernel.midpoint(q, v, acc, h, q_mid, v_mid)
        acc = pin.aba(model, data, q_mid, v_mid, tau)
        q_new, v_new = np.empty(model.nq), np.empty(model.nv)
        diverged = kernel.advance(
            self._plant_c,
            self._plant_s,
            joint,
            index,
            h,
            self._sim_c,
            t,
            q,
            v,
            v_mid,
            acc,
            q_new,
            v_new,
            row,
            self._state[k],
        )
        if diverged >= 0:
            if diverged < n:
                self._diverged(self.exo.joint_names[diverged], t + h, "actuator")
            j = diverged - n
            self._diverged(self._dof_names[j], t + h, f"rate {float(v_new[j])!r} rad/s")
        t_dynamics = clock()
        self.q, self.v = q_new, v_new
        self.t = (k + 1) * h
        self.tick = k + 1
        end = clock()
        alloc_row[2] = end - start
        stages = self.stage_time
        stages[0] += t_alloc - start
        stages[1] += t_task - t_alloc
        stages[2] += t_control - t_task
        stages[3] += t_dynamics - t_control
        stages[4] += end - t_dynamics
        if self.on_tick is not None:
            springs = joint[:, kernel.J_SPRING].tolist() if actuated else [0.0] * n
            extras: dict[str, Any] = {"stiffness": self.stiffness, "spring_torque": springs}
            if self.allocation is not None:
                extras["cartesian_stiffness"] = self.allocation.cartesian_stiffness
            self.on_tick(self.t, self.q, extras)

    def _allocate(self, t: float, q: np.ndarray, v: np.ndarray, k: int, row: np.ndarray) -> None:
        """One allocator solve; an invalid task target is held and recorded, never raised."""
        try:
            target = self.task.target(t, q, v)
            allocation = self.allocator.solve(q, target)
        except ExoVsaError:
            self.rejected_targets += 1
            row[0] = 0.0
            return
        self.allocation = allocation
        self._joint[:, kernel.J_STIFFNESS] = allocation.stiffness
        self._joint[:, kernel.J_TORQUE_LIMIT] = self.allocator.torque_limit(allocation)
        row[0] = 0.0 if allocation.fallback else 1.0
        row[1] = allocation.solve_time
        self.failures += int(allocation.fallback)
        self._cartesian[k] = allocation.cartesian_stiffness

    def _diverged(self, joint: str, t: float, what: str) -> None:
        raise SimulationError(
            f"joint {joint!r} diverged at t = {t:.4f} s ({what}; limit "
            f"{self.settings.max_speed} rad/s)",
            joint=joint,
            time=t,
        )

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
        wall = time.perf_counter()
        pace = self.settings.realtime
        started, t0 = wall, self.t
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
            if bar is not None:
                bar.close()
        return self.log(time.perf_counter() - wall)

    def log(self, wall_time: float | None = None, error: str | None = None) -> SimLog:
        """The log of every tick so far, with derived arrays and metrics."""
        from exo_vsa.sim.metrics import finish_log

        return finish_log(self, wall_time, error)


STAGES = ("allocator", "task", "control", "dynamics", "log")


def _dof_names(model: Any) -> list[str]:
    """Joint name of every velocity index."""
    names = [""] * model.nv
    for j in range(1, model.njoints):
        joint = model.joints[j]
        for d in range(joint.idx_v, joint.idx_v + joint.nv):
            names[d] = model.names[j]
    return names


def _gains_for(dt: float) -> CascadeGains:
    """Default cascade PI gains at the simulator's control rate 1/dt [Hz]."""
    return CascadeGains(rate=1.0 / dt)


def _progress(total: int, show: bool, name: str) -> Any:
    if not show or total < 1000:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=f"simulating {name}", unit="tick", leave=False)


def simulate(
    exo: Any,
    task: Task,
    duration: float | None = None,
    patient: PatientModel | None = None,
    settings: SimSettings | None = None,
    allocator_settings: AllocatorSettings | None = None,
    out_dir: Any = None,
    on_tick: Callable[[float, np.ndarray, dict[str, Any]], object] | None = None,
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

    Raises:
        SimulationError: On divergence (the partial log is kept on the exception as ``log``).
    """
    duration = task.default_duration if duration is None else duration
    sim = Simulator(
        exo, task, patient, settings, allocator_settings, duration=duration, on_tick=on_tick
    )
    log = sim.run(duration)
    if out_dir is not None:
        log.save(out_dir)
    return log


__all__ = ["STAGES", "SimSettings", "Simulator", "simulate"]
