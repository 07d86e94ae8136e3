"""Finishing a run: derived arrays (hand position, interaction torque) and the metrics.

Common metrics (``metrics.json``; SI unless the key names a unit):

- ``task``, ``duration_s``, ``real_time_factor`` (simulated time / wall time of the stepping
  loop, tick 0 left out: it compiles or loads the kernels), ``first_tick_s`` (that tick's wall
  time), ``setup_s`` (the simulator's construction: the task's set-up, e.g. its IK reference)
- ``tracking_rms_joint_rad``: RMS over time and joints of ``q - q_ref`` (null without a
  reference); ``tracking_rms_hand_m``: RMS distance of the hand to ``hand_ref``
- ``interaction_torque_peak_Nm`` / ``interaction_torque_rms_Nm``: torque the exoskeleton applies
  to the arm's joints, max |.| and RMS: with cuffs ``sum_c J_c^T (F_c, M_c)`` of the cuff
  wrenches through the arm's frame Jacobians (logged every tick); welded, the arm-alone
  inverse dynamics minus the patient's torques
- ``max_deflection_fraction``: largest ``|deflection|`` over the deflection where the hard stop
  engages (``max_deflection(pivot)`` grown by the structure in series; 1 = the hard stop)
- ``allocator_failures``: solves that returned the safe command; plus ``allocator_rejected``
  (invalid targets held), ``allocator_solve_median_us`` / ``_p99_us``
- ``exo_work_J``: net work the exoskeleton does on the arm, ``sum tau_interaction * v dt``;
  ``actuator_work_J``: work of the actuators on the links (exo + arm); ``patient_work_J`` that of
  the patient's torques; ``assistance_ratio`` = exo positive work on the arm / (that + the
  patient's positive work), each clipped per joint before summing
- ``torque_share``: ``RMS(tau_exo) / (RMS(tau_exo) + RMS(tau_patient))`` over the arm's
  joints and the run (RMS over time and joints together; ``tau_exo`` the interaction torque,
  ``tau_patient`` the patient's own): who produces the torque on the arm, 1 the device alone,
  0 the patient alone. Unlike the assistance ratio it counts torque that does no work (holding
  the arm against gravity) and is not inflated by ringing.
- ``gravity_support_fraction``: ``sum_t <tau_exo, g_arm(q)> / sum_t <g_arm(q), g_arm(q)>``,
  ``g_arm`` the arm's own gravity torque (Pinocchio, the arm alone at its joint angles): the
  fraction of the arm's weight the device carries (1: all of it, 0: none; negative: it pushes
  the arm down). The ratio of the time sums (not the time average of per-tick ratios, which
  blows up where the hanging arm has ``g_arm ~ 0``): the least-squares ``alpha`` of
  ``tau_exo ~ alpha g_arm``, the per-tick ratio weighted by ``|g_arm|^2``.
- cuffs (the arm in its own chain, ``SimSettings.cuffs``; None when welded):
  ``cuff_force_peak_N`` (cuff name -> largest force magnitude on the skin [N]),
  ``cuff_force_limit_exceeded`` (a quasi-static or transient exceedance of the body-region
  limits, :class:`~exo_vsa.sim.cuffs.CuffLimits`), ``cuff_quasi_static_exceeded_s`` (cuff ->
  longest time above its quasi-static limit [s]), ``cuff_transient_exceeded`` (cuff -> bool),
  ``cuff_force_rms_N`` (cuff -> RMS force [N]), ``cuff_moment_peak_Nm`` (cuff -> largest moment)
- ``stiffness_*``: per-joint mean, min, max [N·m/rad]
- ``cartesian_stiffness_log_error_median`` / ``_p95`` / ``_max``: the per-axis miss
  ``|ln(a^T K a / lambda)|`` of the hand stiffness the patient feels (the springs' K_x plus the
  active part K_a of a hybrid field) along the principal axes of the target K_d
  (:func:`exo_vsa.allocation.miss.axis_misses`), over every solve and axis (null without a
  Cartesian target); a median beyond ln 2 is warned about (``warnings.warn``).
  ``cartesian_stiffness_physical_log_error_*``: the same for the springs alone
- events: ``hard_stop_ticks``, ``limit_contact_ticks``, ``envelope_cut_ticks``,
  ``torque_cut_ticks`` (feed-forward limited to the allocated envelope),
  ``rejected_command_ticks``, ``sensor_fault_ticks`` (a controller refused a measurement);
  ``tick_median_us``, ``tick_p99_us``
- ``events``: the run's safety events (injected faults starting and ending, supervisor
  detections and reactions; :class:`~exo_vsa.safety.events.SafetyEvent` as dicts)
- ``log_stride``: ticks per logged sample (1 unless a long run was decimated to keep memory
  bounded, :class:`~exo_vsa.sim.recorder.Recorder`; event counts are then sample counts)
"""

from __future__ import annotations

import math
import warnings
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from exo_vsa.actuator import kernels
from exo_vsa.allocation.miss import axis_misses_of_solves
from exo_vsa.sim.log import SimLog

if TYPE_CHECKING:
    from exo_vsa.robot import ExoModel
    from exo_vsa.sim.simulator import Simulator


#: Metrics that are wall-clock timings: they differ between two runs of the same physics.
TIMING_METRICS = frozenset(
    {
        "real_time_factor",
        "first_tick_s",
        "setup_s",
        "allocator_solve_median_us",
        "allocator_solve_p99_us",
        "tick_median_us",
        "tick_p99_us",
    }
)


def finish_log(sim: Simulator, wall_time: float | None, error: str | None) -> SimLog:
    """Build the :class:`SimLog` of a run so far (the simulator's recorder, public state) and
    its metrics."""
    exo = sim.exo
    arrays = sim.recorder.arrays(sim.tick)
    coupling = getattr(sim, "coupling", None)
    if coupling is not None:
        # the integrated model holds both chains: the log's q, v, a are the exoskeleton's (the
        # layout of exo.model, as every reader expects), arm_q, arm_v, arm_a the arm's
        for name, exo_index, arm_index in (
            ("q", coupling.exo_q, coupling.arm_q),
            ("v", coupling.exo_v, coupling.arm_v),
            ("a", coupling.exo_v, coupling.arm_v),
        ):
            full = arrays[name]
            arrays[name], arrays[f"arm_{name}"] = full[:, list(exo_index)], full[:, list(arm_index)]
        arrays["interaction_torque"] = arrays["cuff_joint_torque"]
    else:
        arrays["interaction_torque"] = interaction_torques(
            exo,
            arrays["q"],
            arrays["v"],
            arrays["a"],
            arrays["patient_torque"] + arrays["external_torque"],
        )
    arrays["hand_position"] = hand_positions(exo, arrays["q"])
    log = SimLog(
        arrays=arrays,
        task=sim.task.name,
        joint_names=tuple(exo.joint_names),
        hand_frame=exo.hand_frame,
        urdf_xml=getattr(exo, "urdf_xml", "") or "",
        dt=sim.dt * sim.recorder.stride,  # the sample period (long runs are decimated)
        error=error,
    )
    log.metrics = common_metrics(log, sim, wall_time)
    log.metrics.update(stiffness_miss_metrics(log))
    warn_about_the_miss(log.metrics, log.task)
    try:
        log.metrics.update(sim.task.metrics(log))
    except Exception as task_error:  # noqa: BLE001 - a task's extra metrics never lose the log
        log.metrics["task_metrics_error"] = repr(task_error)
    return log


def hand_positions(exo: ExoModel, q: np.ndarray) -> np.ndarray:
    """Hand frame positions [m] (N, 3) for configurations (N, nq), with Pinocchio."""
    model, data = exo.model, exo.model.createData()
    out = np.empty((len(q), 3))
    for k, config in enumerate(q):
        pin.forwardKinematics(model, data, config)
        out[k] = pin.updateFramePlacement(model, data, exo.hand_frame_id).translation
    return out


def interaction_torques(
    exo: ExoModel, q: np.ndarray, v: np.ndarray, a: np.ndarray, applied: np.ndarray
) -> np.ndarray:
    """Torque the exoskeleton applies to the arm [N·m] (N, n): arm-alone inverse dynamics
    (Pinocchio ``rnea`` of ``exo.arm_model``) minus the other torques acting on the arm
    (``applied``: the patient's own and the external wrench's); NaN when no arm is attached."""
    n = len(exo.joint_names)
    if exo.arm_model is None:
        return np.full((len(q), n), np.nan)
    model, data = exo.arm_model, exo.arm_model.createData()
    v_idx = list(exo.v_indices)
    out = np.empty((len(q), n))
    for k in range(len(q)):
        out[k] = pin.rnea(model, data, q[k], v[k], a[k])[v_idx]
    return out - applied


def _rms(x: np.ndarray) -> float | None:
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x**2))) if x.size else None


def common_metrics(log: SimLog, sim: Simulator, wall_time: float | None) -> dict[str, Any]:
    """The metrics every task reports (module docstring)."""
    exo, dt = sim.exo, log.dt
    duration = len(log) * dt
    q_act = log.q[:, list(exo.q_indices)]
    tracking_joint = _rms(q_act - log.q_ref) if np.isfinite(log.q_ref).any() else None
    hand_error = np.linalg.norm(log.hand_position - log.hand_ref, axis=1)
    tracking_hand = _rms(hand_error) if np.isfinite(hand_error).any() else None
    interaction = log.interaction_torque
    finite = interaction[np.isfinite(interaction)]
    bounds = stop_deflections(sim.bank.actuators, log.pivot)
    with np.errstate(divide="ignore", invalid="ignore"):
        fraction = np.where(bounds > 0, np.abs(log.deflection) / bounds, 0.0)
    v_act = log.v[:, list(exo.v_indices)]
    coupled = "arm_v" in log.arrays
    v_arm = log.arm_v if coupled else v_act  # the arm's joint rates (its own chain or welded)
    actuator_power = log.spring_torque * v_act  # on the exo's links, per joint [W]
    arm_power = np.where(np.isfinite(interaction), interaction * v_arm, 0.0)  # exo on the arm
    patient_power = log.patient_torque * v_arm
    positive_exo = float(np.sum(np.clip(arm_power, 0, None)) * dt)  # clipped per joint
    positive_patient = float(np.sum(np.clip(patient_power, 0, None)) * dt)
    # tick 0's solve compiles (or loads) the kernels: first_tick_s, not a solve time
    solve = log.allocator_time[1:][np.isfinite(log.allocator_time[1:])]
    ticks = log.tick_time[1:][np.isfinite(log.tick_time[1:])]
    stiffness = log.stiffness
    return {
        "task": log.task,
        "duration_s": duration,
        "real_time_factor": _real_time_factor(sim, duration, wall_time),
        "first_tick_s": sim.first_tick_time,
        "setup_s": sim.setup_time,
        "tracking_rms_joint_rad": tracking_joint,
        "tracking_rms_hand_m": tracking_hand,
        "interaction_torque_peak_Nm": float(np.abs(finite).max()) if finite.size else None,
        "interaction_torque_rms_Nm": _rms(finite) if finite.size else None,
        "max_deflection_fraction": float(np.nanmax(fraction)) if fraction.size else None,
        "allocator_failures": int(sim.failures),
        "allocator_rejected": int(sim.rejected_targets),
        "allocator_solve_median_us": float(np.median(solve) * 1e6) if solve.size else None,
        "allocator_solve_p99_us": float(np.percentile(solve, 99) * 1e6) if solve.size else None,
        "exo_work_J": float(np.sum(arm_power) * dt),
        "actuator_work_J": float(np.sum(actuator_power) * dt),
        "patient_work_J": float(np.sum(patient_power) * dt),
        "assistance_ratio": positive_exo / (positive_exo + positive_patient)
        if positive_exo + positive_patient > 0
        else None,
        **arm_support_metrics(log, sim),
        **cuff_metrics(log, sim),
        "stiffness_mean_Nm_per_rad": _per_joint(np.mean, stiffness),
        "stiffness_min_Nm_per_rad": _per_joint(np.min, stiffness),
        "stiffness_max_Nm_per_rad": _per_joint(np.max, stiffness),
        "hard_stop_ticks": int(log.hard_stop.sum()),
        "limit_contact_ticks": int(log.limit_contact.sum()),
        "envelope_cut_ticks": int(log.envelope_cut.sum()),
        "torque_cut_ticks": int(log.torque_cut.sum()),
        "rejected_command_ticks": int(log.rejected.sum()),
        "sensor_fault_ticks": int(log.sensor_fault.sum()) if "sensor_fault" in log.arrays else 0,
        "tick_median_us": float(np.median(ticks) * 1e6) if ticks.size else None,
        "tick_p99_us": float(np.percentile(ticks, 99) * 1e6) if ticks.size else None,
        "log_stride": int(sim.recorder.stride),
        "events": [event.as_dict() for event in getattr(sim, "events", ())],
        "error": log.error,
    }


#: A median per-axis miss beyond this [-] (a factor 2) is warned about.
MISS_WARNING = math.log(2.0)


def stiffness_miss_metrics(log: SimLog) -> dict[str, Any]:
    """The ``cartesian_stiffness_log_error_*`` contract keys (module docstring) from the
    solves' ``target_stiffness`` and ``cartesian_stiffness`` (one sample per solve)."""
    solved = log.allocator_status == 1.0
    asked, achieved = log.target_stiffness[solved], log.cartesian_stiffness[solved]
    physical = axis_misses_of_solves(asked, achieved)
    rendered = axis_misses_of_solves(asked, achieved + np.nan_to_num(log.active_stiffness[solved]))
    out: dict[str, Any] = {}
    for prefix, values in (("physical_", physical), ("", rendered)):
        name = f"cartesian_stiffness_{prefix}log_error"
        finite = values.size > 0
        out[f"{name}_median"] = float(np.median(values)) if finite else None
        out[f"{name}_p95"] = float(np.percentile(values, 95)) if finite else None
        out[f"{name}_max"] = float(values.max()) if finite else None
    return out


def warn_about_the_miss(metrics: dict[str, Any], task: str) -> None:
    """``warnings.warn`` when the hand stiffness the patient feels (the rendered one) misses
    its target by more than :data:`MISS_WARNING` in the median."""
    median = metrics.get("cartesian_stiffness_log_error_median")
    if median is not None and median > MISS_WARNING:
        warnings.warn(
            f"{task}: the rendered hand stiffness misses its target by a median factor "
            f"{math.exp(median):.1f} per axis (more than 2; see "
            "cartesian_stiffness_log_error_* in metrics.json)",
            RuntimeWarning,
            stacklevel=3,
        )


def _real_time_factor(sim: Simulator, duration: float, wall_time: float | None) -> float | None:
    """Simulated time over the stepping loop's wall time, without tick 0 (compile or cache
    load of the kernels, first allocator solve; ``first_tick_s``)."""
    if not wall_time:
        return None
    first = sim.first_tick_time or 0.0
    loop = wall_time - first
    simulated = duration - (sim.dt if sim.first_tick_time is not None else 0.0)
    return simulated / loop if loop > 0.0 and simulated > 0.0 else None


def _per_joint(statistic: Any, samples: np.ndarray) -> list[float | None]:
    """``statistic`` over time of each joint's column (None for a run without samples, e.g. one
    stopped on its first tick)."""
    if len(samples) == 0:
        return [None] * samples.shape[1]
    return [float(x) for x in statistic(samples, axis=0)]


def arm_gravity(sim: Simulator, log: SimLog) -> np.ndarray | None:
    """The arm's own gravity torque ``g_arm`` at its joint angles [N·m] (N, n), or None
    without an arm: Pinocchio on the arm alone (its chain with cuffs, else the welded
    ``exo.arm_model``)."""
    coupling = getattr(sim, "coupling", None)
    exo = sim.exo
    if coupling is not None:
        model, q = coupling.arm_chain, log.arm_q
        index = list(range(model.nv))
    elif exo.arm_model is not None:
        model, q, index = exo.arm_model, log.q, list(exo.v_indices)
    else:
        return None
    data = model.createData()
    out = np.empty((len(q), len(index)))
    for k, config in enumerate(q):
        out[k] = pin.computeGeneralizedGravity(model, data, config)[index]
    return out


def arm_support_metrics(log: SimLog, sim: Simulator) -> dict[str, float | None]:
    """``torque_share`` and ``gravity_support_fraction`` (module docstring)."""
    interaction, patient = log.interaction_torque, log.patient_torque
    gravity = arm_gravity(sim, log)
    if gravity is None or not np.isfinite(interaction).all() or len(log) == 0:
        return {"torque_share": None, "gravity_support_fraction": None}
    rms_exo = float(np.sqrt(np.mean(interaction**2)))
    rms_patient = float(np.sqrt(np.mean(patient**2)))
    share = rms_exo / (rms_exo + rms_patient) if rms_exo + rms_patient > 0.0 else None
    weight = float(np.sum(gravity * gravity))
    support = float(np.sum(interaction * gravity)) / weight if weight > 0.0 else None
    return {"torque_share": share, "gravity_support_fraction": support}


def cuff_metrics(log: SimLog, sim: Simulator) -> dict[str, Any]:
    """Peak cuff forces and the body-region limit check (module docstring); None when the
    arm is welded."""
    coupling = getattr(sim, "coupling", None)
    keys = (
        "cuff_force_peak_N",
        "cuff_force_limit_exceeded",
        "cuff_quasi_static_exceeded_s",
        "cuff_transient_exceeded",
        "cuff_force_rms_N",
        "cuff_moment_peak_Nm",
    )
    if coupling is None or len(log) == 0:
        return dict.fromkeys(keys)
    force = np.linalg.norm(log.cuff_force, axis=2)  # (N, n_cuffs)
    moment = np.linalg.norm(log.cuff_moment, axis=2)
    out = sim.settings.cuff_limits.check(coupling.cuffs, force, log.dt)
    out["cuff_force_rms_N"] = {
        c: float(np.sqrt(np.mean(force[:, i] ** 2))) for i, c in enumerate(coupling.cuffs)
    }
    out["cuff_moment_peak_Nm"] = {
        c: float(moment[:, i].max()) for i, c in enumerate(coupling.cuffs)
    }
    return out


def stop_deflections(actuators: Any, pivot: np.ndarray) -> np.ndarray:
    """Deflection [rad] where the hard stop engages (N, n) at pivots (N, n) [m]:
    :func:`exo_vsa.actuator.kernels.contact_deflection` of each joint's actuator record (the
    spring's travel grown by the structure in series; inf at the rigid end)."""
    out = np.empty(pivot.shape)
    kernels.contact_deflections(actuators, np.ascontiguousarray(pivot, dtype=float), out)
    return out
