"""Multi-joint simulation tests: passive physics, gravity compensation, rendered stiffness,
divergence handling, the log, and another arm through the same simulator."""

import json
import math
from pathlib import Path

import example_robot_data as erd
import numpy as np
import pinocchio as pin
import pytest
from _sim_tasks import Free

from exo_vsa.actuator import vsm
from exo_vsa.allocation import ImpedanceTarget
from exo_vsa.exceptions import ParameterError, SimulationError
from exo_vsa.patients import PatientModel
from exo_vsa.robot import load_exoskeleton
from exo_vsa.sim import SimLog, SimSettings, Simulator, simulate
from exo_vsa.tasks import Task


class Hold(Task):
    """Hold the initial posture: joint stiffness targets and gravity compensation at q."""

    name = "hold"

    def __init__(self, stiffness=500.0, q0=None, wrench=None, wrench_start=0.0):
        self.stiffness, self.q0, self.wrench, self.wrench_start = (
            stiffness,
            q0,
            wrench,
            wrench_start,
        )

    def setup(self, exo, duration, dt):
        neutral = super().setup(exo, duration, dt)
        self.q0 = neutral if self.q0 is None else np.asarray(self.q0, float)
        self.n = len(exo.joint_names)
        return self.q0.copy()

    def target(self, t, q, v):
        return ImpedanceTarget(
            joint_stiffness=np.full(self.n, self.stiffness), joint_torque=self.exo.gravity(q)
        )

    def command(self, t, q, v):
        return self.q0, self.exo.gravity(q)

    def reference(self, t):
        return self.q0, None

    def external_wrench(self, t, q, v):
        return self.wrench if (self.wrench is not None and t >= self.wrench_start) else None


class Damped(PatientModel):
    """A relaxed arm reduced to viscous joint damping [N·m·s/rad]."""

    def __init__(self, damping=2.0):
        self.damping = damping

    def torque(self, t, q, v):
        return -self.damping * v[:4]


@pytest.fixture(scope="module")
def exo():
    """The default exoskeleton with its 50th-percentile patient."""
    return load_exoskeleton()


def passive_run(exo, dt, duration=5.0):
    settings = SimSettings(dt=dt, actuators=False, limits=False, allocator_rate=100.0, cuffs=False)
    sim = Simulator(exo, Free([0.3, 0.4, 0.2, 0.5]), settings=settings, duration=duration)
    return sim.run(duration)


def test_passive_physics_conserves_energy_and_converges(exo):
    """No actuators, damping or stops, arm welded: energy within 1e-3 of peak KE over 5 s; dt/2
    < 1e-3 rad over 3 s."""
    model, data = exo.model, exo.model.createData()
    log = passive_run(exo, 1e-3)
    kinetic = np.array(
        [pin.computeKineticEnergy(model, data, q, v) for q, v in zip(log.q, log.v, strict=True)]
    )
    energy = kinetic + np.array([pin.computePotentialEnergy(model, data, q) for q in log.q])
    assert kinetic.max() > 1.0  # it really swings [J]
    assert (energy.max() - energy.min()) < 1e-3 * kinetic.max()
    fine = passive_run(exo, 5e-4)
    # the first 3 s: the free double pendulum is chaotic (with Winter's segments the shoulder
    # rotation spins up; the dt/2 difference reaches 1.8e-3 rad by 5 s)
    assert np.abs(fine.q[::2][:3000] - log.q[:3000]).max() < 1e-3


def test_gravity_compensation_holds_posture(exo):
    """Allocator -> CascadePI -> motors -> springs hold the neutral posture within 1 deg."""
    log = simulate(exo, Hold(500.0), duration=2.0)
    error = log.q[-500:] - exo.neutral()
    assert np.degrees(np.abs(error)).max() < 1.0
    assert log.metrics["allocator_failures"] == 0
    assert log.metrics["hard_stop_ticks"] == 0


def test_rendered_cartesian_stiffness_matches_allocator(exo):
    """A small hand force displaces the hand by the compliance the allocator reported (10 %)."""
    results = {}
    for label, wrench in (("none", None), ("push", np.array([0.0, 0.0, -3.0, 0, 0, 0]))):
        task = Hold(300.0, wrench=wrench, wrench_start=1.5)
        sim = Simulator(exo, task, duration=4.0, settings=SimSettings(progress=False))
        log = sim.run(4.0)
        results[label] = (log.hand_position[-1000:].mean(axis=0), sim.allocation)
    displacement = results["push"][0] - results["none"][0]
    compliance = results["push"][1].cartesian_compliance
    expected = compliance @ np.array([0.0, 0.0, -3.0])
    assert np.linalg.norm(displacement - expected) < 0.1 * np.linalg.norm(expected)


def test_divergence_is_caught_with_joint_and_time(exo):
    """A divergence stops the run with a SimulationError naming joint and time; log kept."""
    settings = SimSettings(actuators=False, limits=False, max_speed=0.5)
    sim = Simulator(exo, Free([0.3, 0.4, 0.2, 0.5]), settings=settings, duration=2.0)
    with pytest.raises(SimulationError) as info:
        sim.run(2.0)
    error = info.value
    assert error.joint in exo.joint_names and 0.0 < error.time < 2.0
    assert str(round(error.time, 4))[:4] in str(error)
    partial = error.log  # type: ignore[attr-defined]
    assert len(partial) == sim.tick and partial.error


def test_log_round_trip(exo, tmp_path):
    """SimLog.save writes log.npz + strict-JSON metrics; SimLog.load reads it back in one call."""
    log = simulate(exo, Hold(500.0), duration=0.3, out_dir=tmp_path)
    back = SimLog.load(tmp_path)
    assert back.task == "hold" and back.joint_names == log.joint_names
    for name in ("q", "stiffness", "spring_torque", "interaction_torque", "hand_position"):
        assert np.array_equal(getattr(back, name), getattr(log, name), equal_nan=True)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    for key in (
        "task",
        "duration_s",
        "real_time_factor",
        "tracking_rms_joint_rad",
        "tracking_rms_hand_m",
        "interaction_torque_peak_Nm",
        "interaction_torque_rms_Nm",
        "max_deflection_fraction",
        "allocator_failures",
    ):
        assert key in metrics
    assert metrics["duration_s"] == pytest.approx(0.3)


def test_interaction_torque_is_arm_inverse_dynamics(exo):
    """Held still, the interaction torque equals the arm's gravity torque (arm-alone rnea)."""
    log = simulate(exo, Hold(300.0), duration=3.0, patient=Damped(2.0))
    data = exo.arm_model.createData()
    q = log.q[-300:].mean(axis=0)
    arm_gravity = pin.rnea(exo.arm_model, data, q, np.zeros(4), np.zeros(4))
    assert np.abs(log.v[-300:]).max() < 0.01  # still [rad/s]
    assert np.allclose(log.interaction_torque[-300:].mean(axis=0), arm_gravity, atol=0.05)


def test_a_damped_hold_on_compliant_cuffs_is_still(exo):
    """Cuffs and rendered damping on (the defaults): a 300 N·m/rad hold comes to rest (damping
    resolved against the welded inertia alone drove a 30 Hz limit cycle, 1.2 rad/s)."""
    settings = SimSettings(progress=False)
    assert settings.cuffs and settings.rendered_damping and exo.coupling is not None
    log = simulate(exo, Hold(300.0), duration=3.0, patient=Damped(2.0), settings=settings)
    assert np.abs(log.v[-300:]).max() < 0.01  # [rad/s]


def test_range_of_motion_stop_is_a_logged_contact(exo):
    """An equilibrium beyond the elbow's upper limit drives it into a logged, stiff stop."""
    upper = exo.upper[3]
    task = Hold(300.0, q0=[0.3, 0.5, 0.0, upper - 0.05])
    task.command = lambda t, q, v: (np.array([0.3, 0.5, 0.0, upper + 0.3]), task.exo.gravity(q))
    log = simulate(exo, task, duration=1.5)
    assert log.metrics["limit_contact_ticks"] > 0
    assert log.q[:, 3].max() < upper + 0.1  # the stop holds (padded contact)


def test_allocator_rate_changes_nothing_that_matters(exo):
    """100 Hz (default) vs 1 kHz allocation: the held posture differs by < 0.05 deg."""
    finals = []
    for rate in (100.0, 1000.0):
        log = simulate(exo, Hold(500.0), duration=1.0, settings=SimSettings(allocator_rate=rate))
        finals.append(log.q[-1])
    assert np.degrees(np.abs(finals[0] - finals[1])).max() < 0.05


def test_ur5_runs_with_dso_vsas_on_every_joint():
    """example-robot-data's UR5 through the same loader and simulator, 1 s."""
    path = erd.getModelPath("ur_description/urdf/ur5_robot.urdf")
    ur5 = load_exoskeleton(f"{path}/ur_description/urdf/ur5_robot.urdf")
    assert len(ur5.joint_names) == 6
    q0 = np.array([0.0, -1.4, 0.3, -1.0, -1.2, 0.0])  # upright-ish: gravity within 55.7 N·m
    log = simulate(ur5, Hold(2000.0, q0=q0), duration=1.0)
    assert len(log) == 1000 and log.error is None
    assert np.isfinite(log.q).all()
    assert np.degrees(np.abs(log.q[-1] - q0)).max() < 5.0


def test_initial_state_is_static_equilibrium(exo):
    """At t = 0 springs and motors already hold the task's torque: 0.2 s barely move (below
    0.02 rad/s: the arm settled in its cuffs and the gears' backlash leave a small transient;
    the same with the welded arm)."""
    initial = vsm.stiffness(exo.actuator_params[0], SimSettings().initial_pivot)
    log = simulate(exo, Hold(float(initial)), duration=0.2)
    assert np.abs(log.v).max() < 0.02  # [rad/s]
    welded = simulate(exo, Hold(float(initial)), duration=0.2, settings=SimSettings(cuffs=False))
    assert np.abs(welded.v).max() < 0.02  # [rad/s]
    assert math.isfinite(log.metrics["max_deflection_fraction"])


def test_bad_settings_raise():
    """Settings validation names the field."""
    from exo_vsa.exceptions import ParameterError

    with pytest.raises(ParameterError, match="dt"):
        SimSettings(dt=0.0)
    with pytest.raises(ParameterError, match="allocator_rate"):
        SimSettings(allocator_rate=5000.0)


def test_bad_task_commands_are_held_and_recorded(exo):
    """NaN commands from a task for 0.2 s: the run goes on, the last valid command is held."""
    task = Hold(500.0)
    command = task.command

    def faulty(t, q, v):
        q_eq, torque = command(t, q, v)
        return (q_eq * np.nan, torque) if 0.3 <= t < 0.5 else (q_eq, torque)

    task.command = faulty
    log = simulate(exo, task, duration=1.0)
    assert log.error is None and np.isfinite(log.q).all()
    assert log.metrics["rejected_command_ticks"] >= 4 * 190  # every joint, every bad tick
    assert np.degrees(np.abs(log.q[-1] - exo.neutral())).max() < 1.0


def test_wrongly_sized_task_commands_raise_before_the_compiled_loop(exo):
    """A task returning 3 equilibria for 4 joints gets a ParameterError naming the field (the
    compiled loop would read past the array)."""
    task = Hold(500.0)
    command = task.command
    task.command = lambda t, q, v: (command(t, q, v)[0][:3], command(t, q, v)[1])
    sim = Simulator(exo, task, duration=0.01)
    with pytest.raises(ParameterError, match="q_eq"):
        sim.step()
    assert sim.tick == 0


def test_stiffness_and_torque_limit_are_assignable_between_solves(exo):
    """Setting Simulator.stiffness / torque_limit reaches the next tick (compiled bank), a bad
    value raises; the controllers' status reflects the bank's last tick."""
    sim = Simulator(exo, Hold(500.0), duration=0.1)
    sim.step()  # the first tick solves
    sim.stiffness = [5.0, 5.0, 5.0, 5.0]
    sim.torque_limit = [0.0, 0.0, 0.0, 0.0]
    sim.step()
    log = sim.log()
    assert np.array_equal(log.stiffness[1], [5.0] * 4)
    assert np.array_equal(log.torque_ff[1], [0.0] * 4) and log.torque_cut[1].any()
    assert sim.stiffness == [5.0] * 4 and sim.torque_limit == [0.0] * 4
    assert sim.bank.status(0).deflection_active
    with pytest.raises(ParameterError, match="stiffness"):
        sim.stiffness = [1.0, math.nan, 1.0, 1.0]
    with pytest.raises(ParameterError, match="torque_limit"):
        sim.torque_limit = [1.0, 1.0]


def test_kernel_cache_is_keyed_by_every_kernel_source():
    """The numba cache folder is named after a hash of all kernel sources (a stale compiled
    caller cannot survive an edit of a callee in another file), and it is exo_vsa's alone."""
    import numba
    from numba.core import caching

    from exo_vsa import _numba
    from exo_vsa.actuator import laws

    assert _numba.sources_digest() in str(_numba.cache_dir())
    # our kernels are cached in our folder; another library's are not
    ours = caching.FunctionCache(laws.stiffness.py_func)._cache_path
    assert ours.startswith(str(_numba.cache_dir()))

    def foreign(x):  # noqa: ANN001, ANN202 - defined in the tests, not in exo_vsa
        return x

    theirs = caching.FunctionCache(numba.njit(foreign).py_func)._cache_path
    assert not theirs.startswith(str(_numba.cache_dir().parent))
    # every module compiling with the shared njit is hashed (a new kernel file must be listed)
    package = Path(_numba.__file__).parent
    compiled = {
        path.relative_to(package).as_posix()
        for path in package.rglob("*.py")
        if "from exo_vsa._numba import" in path.read_text() and "njit" in path.read_text()
    }
    assert compiled and compiled <= set(_numba.KERNEL_SOURCES)


def test_log_has_every_declared_column(exo):
    """The log's arrays are the recorder's declared columns (merged where declared), one row
    per tick, with the units the declaration gives."""
    from exo_vsa.sim.recorder import COLUMNS, MERGED

    log = simulate(exo, Hold(300.0), duration=0.05)
    merged = {part for parts in MERGED.values() for part in parts}
    expected = {c.name for c in COLUMNS} - merged | set(MERGED)
    assert expected <= set(log.arrays)
    assert all(len(log.arrays[name]) == 50 for name in expected)
    assert log.current.shape == (50, 8) and log.q_eq.shape == (50, 4)
    assert all(c.unit for c in COLUMNS)


def test_quantise_kernel_passes_non_finite_angles_through():
    """A NaN or inf reading stays NaN/inf (numba's floor would make it a huge finite angle)."""
    from exo_vsa.sim.kernel import _quantise

    assert math.isnan(_quantise(math.nan, 1e-3))
    assert _quantise(math.inf, 1e-3) == math.inf
    assert _quantise(0.01234, 1e-3) == pytest.approx(0.012)


def test_tick_callback_sees_every_tick(exo):
    """on_tick (a viewer's hook) is called once per tick with the time and the stiffness."""
    seen = []
    simulate(
        exo,
        Hold(500.0),
        duration=0.3,
        settings=SimSettings(realtime=True),  # paced run: the same ticks
        on_tick=lambda t, q, extras: seen.append((t, "stiffness" in extras)),
    )
    assert len(seen) == 300 and all(flag for _, flag in seen)
    assert seen[-1][0] == pytest.approx(0.3)


def test_interaction_torque_discounts_the_external_wrench(exo):
    """With a 5 N push at the hand the exo's torque on the arm is arm gravity minus J^T F."""
    wrench = np.array([0.0, 0.0, -5.0, 0.0, 0.0, 0.0])
    log = simulate(exo, Hold(300.0, wrench=wrench), duration=3.0, patient=Damped(2.0))
    # the arm's own posture (its chain, in its cuffs): the wrench acts on the patient's hand
    q = log.arm_q[-300:].mean(axis=0)
    data = exo.arm_model.createData()
    gravity = pin.rnea(exo.arm_model, data, q, np.zeros(4), np.zeros(4))
    jac = pin.computeFrameJacobian(
        exo.model, exo.model.createData(), q, exo.hand_frame_id, pin.LOCAL_WORLD_ALIGNED
    )
    expected = gravity - jac.T @ wrench
    assert np.allclose(log.external_torque[-1], (jac.T @ wrench), atol=0.05)
    assert np.allclose(log.interaction_torque[-300:].mean(axis=0), expected, atol=0.05)


class Preloaded(Task):
    """Start every internal gear deflected by a fraction of its hard-stop deflection (through
    a feed-forward at t = 0), then nothing: with unpowered motors the springs ring freely."""

    name = "preloaded"

    def __init__(self, torque):
        self.torque = np.asarray(torque, float)

    def target(self, t, q, v):
        return ImpedanceTarget(joint_torque=np.zeros(len(self.torque)))

    def command(self, t, q, v):
        return np.asarray(self.exo.neutral(), float), self.torque


def _lossless_ring(stiffness, dt, duration=1.0):
    """Energy [J] over time of the exo's springs ringing without any dissipation (no gravity,
    motors unpowered and frictionless, no spring or structural damping) at one joint
    stiffness [N·m/rad], and the elbow's deflection."""

    from exo_vsa.actuator import DynamicsParams, laws
    from exo_vsa.actuator.kernels import contact_deflection
    from exo_vsa.actuator.records import mass_matrix, pack_actuator

    exo = load_exoskeleton()
    exo.model.gravity = pin.Motion.Zero()
    dynamics = DynamicsParams().without_dissipation().without_losses()
    params = exo.actuator_params[0]
    a = pack_actuator(params, dynamics)
    law = laws.law_for_series(a, stiffness)
    pivot = laws.pivot_for_stiffness(a, law)
    preload = 0.3 * contact_deflection(a, pivot) * stiffness  # [N·m], 30 % of the stop
    settings = SimSettings(
        dt=dt, controlled=False, limits=False, initial_pivot=pivot, progress=False, cuffs=False
    )
    sim = Simulator(exo, Preloaded(np.full(4, preload)), settings=settings, dynamics=dynamics)
    log = sim.run(duration)
    data = exo.model.createData()
    links = np.array(
        [pin.computeKineticEnergy(exo.model, data, q, v) for q, v in zip(log.q, log.v, strict=True)]
    )
    (m_pp, m_pv), (_, m_vv) = mass_matrix(params, dynamics)
    n1, n2, rho = params.ratio_ring, params.ratio_sun, params.sun_radius / params.ring_radius
    w1, w2 = log.motor_speed[:, :4] / n1, log.motor_speed[:, 4:] / n2  # ring, sun rates
    rate_pivot = (w1 - w2) / (1.0 + rho)
    rate_pos = w2 + rate_pivot
    gears = 0.5 * (m_pp * rate_pos**2 + 2 * m_pv * rate_pos * rate_pivot + m_vv * rate_pivot**2)
    k = np.vectorize(lambda lever: laws.series_stiffness(a, lever))(log.pivot)
    springs = 0.5 * k * log.deflection**2
    energy = links + gears.sum(axis=1) + springs.sum(axis=1)
    return log.t, energy, log.deflection[:, 3]


@pytest.mark.parametrize("stiffness", [3.0, 165.0, 3000.0, 64000.0])
def test_spring_step_adds_no_numerical_damping(stiffness):
    """With all dissipation removed, the springs' energy decay reads as a damping ratio below
    10 % of the mechanism's own passive one (0.006) from 3 to 64,000 N·m/rad (implicit
    midpoint: the linearly implicit Euler step read 0.015 at 165 N·m/rad)."""
    t, energy, elbow = _lossless_ring(stiffness, 1e-3)
    spectrum = np.abs(np.fft.rfft(elbow - elbow.mean()))
    omega = 2 * math.pi * np.fft.rfftfreq(len(elbow), t[1] - t[0])[np.argmax(spectrum[1:]) + 1]
    zeta = -math.log(energy[-1] / energy[0]) / (2.0 * omega * (t[-1] - t[0]))
    assert abs(zeta) < 0.1 * 0.006, (omega, zeta)


def test_spring_step_energy_error_converges_as_h_squared():
    """The lossless ring's energy error at 1 s falls about fourfold per halving of the step
    (second order), with the control period held at 1 ms."""
    errors = []
    for dt in (1e-3, 5e-4, 2.5e-4):
        _, energy, _ = _lossless_ring(3000.0, dt)
        errors.append(abs(energy[-1] - energy[0]) / energy[0])
    assert errors[0] / errors[1] > 3.0 and errors[1] / errors[2] > 3.0, errors


class NaNAtElbow(PatientModel):
    """A patient model that returns NaN at the elbow from ``start`` [s] on."""

    def __init__(self, start=0.0):
        self.start = start

    def reset(self, exo):
        self.out = np.zeros(len(exo.joint_names))

    def torque(self, t, q, v):
        self.out[:] = 0.0
        if t >= self.start:
            self.out[3] = math.nan
        return self.out


def test_a_nan_is_named_where_it_starts(exo):
    """A NaN patient torque at the elbow is reported at the elbow (not at the first joint it
    reached through the mass matrix), with its time."""
    with pytest.raises(SimulationError) as caught:
        simulate(exo, Hold(300.0), duration=0.2, patient=NaNAtElbow(0.05))
    assert caught.value.joint == exo.joint_names[3] and caught.value.time == pytest.approx(0.05)


def test_an_error_on_the_first_tick_keeps_a_typed_error_and_an_empty_log(exo):
    """A SimulationError on tick 0 is raised as such, with an empty log whose metrics exist
    (no untyped error from statistics of nothing)."""
    with pytest.raises(SimulationError) as caught:
        simulate(exo, Hold(300.0), duration=0.1, patient=NaNAtElbow(0.0))
    log = caught.value.log
    assert len(log) == 0 and log.metrics["stiffness_max_Nm_per_rad"] == [None] * 4


def test_long_runs_keep_memory_bounded_by_decimation(exo):
    """With a bound of 64 rows, a 0.5 s run keeps at most 64 evenly spaced samples covering
    the whole run (the stride doubles), and the log says so."""
    sim = Simulator(exo, Hold(300.0), duration=0.5)
    sim.recorder = type(sim.recorder)(sim.n, sim.model.nv, 10, max_rows=64)
    log = sim.run(0.5)
    assert len(log) <= 64 and log.metrics["log_stride"] == 8
    assert np.allclose(np.diff(log.t), 8e-3) and log.t[0] == 0.0 and log.t[-1] > 0.49
    assert sim.recorder.rows.nbytes <= 65 * sim.recorder.dtype.itemsize


def test_settings_refuse_the_rigid_end_and_accept_numpy_scalars(exo):
    """initial_pivot at the rigid end is a typed error naming it; numpy scalars are numbers."""
    with pytest.raises(ParameterError, match="initial_pivot"):
        Simulator(exo, Hold(300.0), settings=SimSettings(initial_pivot=0.06), duration=0.1)
    assert SimSettings(dt=np.float32(1e-3), control_period=np.float64(1e-3)).dt == np.float32(1e-3)


@pytest.mark.parametrize("pause", [True, False])
def test_run_pauses_the_garbage_collector_and_restores_it(exo, pause):
    """``SimSettings.pause_gc``: the cyclic collector is off during ``run()`` (on when False)
    and as it was afterwards, also when the run raises."""
    import gc

    seen = []
    settings = SimSettings(progress=False, pause_gc=pause, cuffs=False)
    sim = Simulator(
        exo,
        Hold(),
        settings=settings,
        duration=0.02,
        on_tick=lambda t, q, extras: seen.append(gc.isenabled()),
    )
    assert gc.isenabled()
    sim.run()
    assert gc.isenabled() and seen and all(on is (not pause) for on in seen)

    def explode(t, q, extras):
        raise SimulationError("stop here")

    failing = Simulator(exo, Hold(), settings=settings, duration=0.02, on_tick=explode)
    with pytest.raises(SimulationError):
        failing.run()
    assert gc.isenabled()
