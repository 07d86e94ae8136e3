"""The fault campaign: every fault kind on two tasks, each scenario run three ways.

For each scenario (a fault on a task, for each arm side and misalignment the model supports):

1. the task without the fault (shared by the task's scenarios; also run with the supervisor on,
   to count false detections; :data:`STATE_WARNINGS` listed apart),
2. with the fault and the supervisor off,
3. with the fault and the supervisor on.

Each run is short (:data:`DURATION`, the fault at :data:`FAULT_TIME`) and the model is loaded
once per arm variant. Cuff forces come from the cuff-force provider
(:func:`exo_vsa.safety.cuffs.cuff_forces`). Rules (issue 15): with the supervisor on, no
scenario exceeds a body-region limit (quasi-static: above it for longer than 0.5 s; transient:
any sample above the transient limit) unless the run without the fault already does, and its
peak is never above the supervisor-off peak (within :data:`PEAK_TOLERANCE_N` or
:data:`PEAK_TOLERANCE_FRACTION`, the larger; when the supervisor-off run diverged, of the
larger of its peak before the divergence and the no-fault peak). A patient fault's own force
is the patient's: the force its torque presses into the cuff that holds the segment it drives
(:func:`patient_forces`, computed per sample from the fault's torque and the cuff's lever arm)
is reported (``patient_force_N``, ``patient_limit_exceeded``, ``patient_events``; and
``patient_into_stop``: the torque drove the joint into the exoskeleton's range-of-motion stop)
and left out of the forces counted against the supervisor (``counted_peak_N``,
``limit_exceeded``: the forces above it).

Arm side and misalignment: passed to :func:`~exo_vsa.robot.load_exoskeleton` when it accepts
them (``side`` / ``arm`` and ``misalignment`` keywords, or fields of
:class:`~exo_vsa.robot.Anthropometry`); otherwise the campaign runs the right arm without
misalignment and says so in each row's ``variant_note``.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from exo_vsa.exceptions import SimulationError
from exo_vsa.safety.cuffs import CUFF_LIMITS, cuff_forces, exceedances, peaks
from exo_vsa.safety.events import SafetyEvent
from exo_vsa.safety.faults import FAULT_KINDS, Fault
from exo_vsa.safety.supervisor import SupervisorSettings

#: Simulated time of each run [s].
DURATION = 3.0
#: Onset of every fault [s] (after the start's transients, before the task's motion ends).
FAULT_TIME = 1.0
#: The campaign's tasks (two, with different motions and impedances).
TASKS = ("passive-rom", "assist-reaching")
#: The contract keys of every row of ``faults.json`` (more keys follow them).
CONTRACT_KEYS = (
    "scenario",
    "fault",
    "task",
    "detected",
    "detection_delay_s",
    "reaction",
    "cuff_force_peak_N",
    "supervisor_off_peak_N",
    "no_fault_peak_N",
    "limit_exceeded",
    "completed",
)

#: Fault kind -> the fault the campaign injects (the joint where it matters most: the elbow,
#: whose forearm cuff has the shortest lever; the gravity-loaded shoulder flexion for the
#: current limit).
CAMPAIGN_FAULTS: dict[str, Fault] = {
    "encoder_dropout": Fault("encoder_dropout", "elbow_flexion", FAULT_TIME),
    "encoder_stuck": Fault("encoder_stuck", "elbow_flexion", FAULT_TIME),
    "encoder_noise": Fault("encoder_noise", "elbow_flexion", FAULT_TIME),
    "encoder_nan": Fault("encoder_nan", "elbow_flexion", FAULT_TIME),
    "motor_encoder_dropout": Fault(
        "encoder_dropout", "shoulder_flexion", FAULT_TIME, sensor="motor_1"
    ),
    "motor_power_loss": Fault("motor_power_loss", "elbow_flexion", FAULT_TIME, motor=1),
    "current_saturation": Fault("current_saturation", "shoulder_flexion", FAULT_TIME),
    "command_latency": Fault("command_latency", "elbow_flexion", FAULT_TIME),
    "command_jitter": Fault("command_jitter", "elbow_flexion", FAULT_TIME),
    "allocator_timeout": Fault("allocator_timeout", "elbow_flexion", FAULT_TIME),
    "patient_push": Fault("patient_push", "elbow_flexion", FAULT_TIME),
    "patient_spasm": Fault("patient_spasm", "elbow_flexion", FAULT_TIME),
}
_PATIENT_FAULTS = ("patient_push", "patient_spasm")
#: Numerical tolerance of "the supervisor-on peak is never above the supervisor-off peak"
#: [N] and [-]: the larger of the two applies. The runs are the same to the bit until the
#: first detection; after it, two trajectories that the supervisor leaves physically alike
#: still differ by the controllers' quantisation: one output-encoder count (0.38 mrad) on a
#: 3000 N·m/rad joint is 1.1 N·m, 0.2-0.5 N at a cuff once the 3 kN/m cuff and the arm
#: share it; 1 % is a tenth of the cuff stiffness's own uncertainty (1-5 kN/m).
PEAK_TOLERANCE_N = 0.5
PEAK_TOLERANCE_FRACTION = 0.01
#: Shortest lever arm of a cuff about a joint that counts as the joint moving it [m].
_LEVER_MIN = 0.01


@dataclass(frozen=True)
class Variant:
    """An arm side and a misalignment of the exoskeleton's joint centres [m]."""

    side: str = "right"
    misalignment: float = 0.0

    @property
    def label(self) -> str:
        """Short name, e.g. ``right`` or ``left+2cm``."""
        extra = f"+{self.misalignment * 100:.0f}cm" if self.misalignment else ""
        return self.side + extra


@dataclass(frozen=True)
class Scenario:
    """One campaign scenario.

    Attributes:
        name: Unique name (``<fault>@<task>/<variant>``).
        fault_name: The :data:`CAMPAIGN_FAULTS` key.
        fault: The injected fault.
        task: Task id (:data:`exo_vsa.tasks.TASKS`).
        variant: Arm side and misalignment.
    """

    name: str
    fault_name: str
    fault: Fault
    task: str
    variant: Variant


def supported_variants() -> tuple[list[Variant], str]:
    """The arm variants of the campaign: both arms, aligned and with the exoskeleton's elbow
    2 cm distal of the anatomical one (issue 14's compliant cuffs); no note."""
    variants = [Variant(side) for side in ("right", "left")]
    variants += [Variant(v.side, 0.02) for v in list(variants)]
    return variants, ""


def load_variant(variant: Variant) -> Any:
    """The exoskeleton for a variant: the default body on that arm side, the exoskeleton's
    elbow ``variant.misalignment`` [m] distal along the humerus."""
    from exo_vsa.robot import Anthropometry, load_exoskeleton
    from exo_vsa.robot.misalignment import Misalignment

    offset = Misalignment(elbow=(0.0, 0.0, -variant.misalignment))
    body = Anthropometry(side=variant.side, misalignment=offset)
    return load_exoskeleton(anthropometry=body)


def scenarios(
    kinds: Sequence[str] | None = None,
    tasks: Sequence[str] = TASKS,
    variants: Sequence[Variant] | None = None,
) -> list[Scenario]:
    """Every campaign fault (or ``kinds``, :data:`CAMPAIGN_FAULTS` keys) on every task and
    variant."""
    chosen = list(CAMPAIGN_FAULTS) if kinds is None else list(kinds)
    variants = list(variants) if variants is not None else supported_variants()[0]
    out = []
    for variant in variants:
        for task in tasks:
            for name in chosen:
                fault = CAMPAIGN_FAULTS[name]
                out.append(Scenario(f"{name}@{task}/{variant.label}", name, fault, task, variant))
    return out


@dataclass
class _Run:
    """One simulated run's outcome."""

    forces: dict[str, np.ndarray]
    peaks: dict[str, float]
    events: list[dict[str, Any]]
    completed: bool
    error: str | None
    dt: float
    patient_force: dict[str, np.ndarray]  # the patient's own cuff force per sample [N]
    patient_stop: np.ndarray  # samples where a patient fault pushes into a ROM stop
    wall_s: float

    @property
    def counted(self) -> dict[str, np.ndarray]:
        """The cuff forces counted against the exoskeleton [N]: the part above the patient's
        own (:func:`patient_forces`), 0 where the patient's own force is the larger (the
        exoskeleton then adds nothing to it); without a patient fault, the forces."""
        return {
            name: np.maximum(values - self.patient_force[name], 0.0)
            for name, values in self.forces.items()
        }


def _run(
    exo: Any, task: str, faults: list[Fault] | None, supervisor: SupervisorSettings | None
) -> _Run:
    from exo_vsa.sim.simulator import SimSettings, simulate
    from exo_vsa.tasks import TASKS as TASK_CLASSES

    started = time.perf_counter()
    settings = SimSettings(progress=False)
    try:
        log = simulate(
            exo,
            TASK_CLASSES[task](),
            DURATION,
            settings=settings,
            faults=faults,
            supervisor=supervisor,
        )
        completed, error = log.error is None, log.error
    except SimulationError as failure:
        log = failure.log  # type: ignore[attr-defined]
        completed, error = False, str(failure)
    forces = cuff_forces(exo, log)
    own = patient_forces(exo, log, faults or [])
    return _Run(
        forces,
        peaks(forces),
        list(log.metrics.get("events", [])),
        completed,
        error,
        log.dt,
        own,
        _into_stop(exo, log, faults or []),
        time.perf_counter() - started,
    )


def patient_forces(exo: Any, log: Any, faults: Sequence[Fault]) -> dict[str, np.ndarray]:
    """Cuff name -> the patient's own cuff force per logged sample [N]: the torque a patient
    fault adds to its joint (:meth:`Fault.patient_torque`) over the lever arm of the cuff
    through which the segment it drives is held (:func:`cuff_lever_arms` at the logged
    posture: the forearm cuff for the elbow). The forearm touches the exoskeleton only at
    that cuff, whose moment capacity is a few N·m/rad (:class:`~exo_vsa.sim.cuffs.CuffParams`):
    whatever holds the arm (the exoskeleton's springs, its range-of-motion stop, its inertia
    when it gives way), that cuff carries at least this force once the arm stops. It is the
    force of the patient's muscles: no reaction of the exoskeleton takes it away. Zero without
    a patient fault. (The upper-arm cuff's share depends on how the trunk holds the shoulder
    and is not attributed: it stays counted.)"""
    n = len(log)
    names = tuple(CUFF_LIMITS)
    out = {name: np.zeros(n) for name in names}
    patient = [fault for fault in faults if fault.kind in _PATIENT_FAULTS]
    if not patient or n == 0:
        return out
    t = np.asarray(log.t, dtype=float)
    joints = list(exo.joint_names)
    torque = np.zeros((n, len(joints)))
    for fault in patient:
        column = joints.index(fault.joint)
        torque[:, column] += [fault.patient_torque(float(time_s)) for time_s in t]
    data = exo.model.createData()
    configurations = np.asarray(log.q)
    for k in np.flatnonzero(np.abs(torque).sum(axis=1) > 0.0):
        levers = cuff_lever_arms(exo, configurations[k], data)
        for pushed in np.flatnonzero(torque[k]):
            column = int(pushed)
            # the segment the joint drives touches the exoskeleton first at the most proximal
            # cuff that the joint moves (lever arm above 1 cm)
            moved = np.flatnonzero(levers[:, column] > _LEVER_MIN)
            if len(moved):
                c = int(moved[0])
                out[names[c]][k] += abs(torque[k, column]) / levers[c, column]
    return out


def cuff_lever_arms(exo: Any, q: np.ndarray, data: Any = None) -> np.ndarray:
    """Each cuff's lever arm about each actuated joint's axis at ``q`` [rad]: (cuffs, n) [m],
    the distance from the cuff frame's origin to the joint's axis (the norm of the
    translational column of the cuff frame's Jacobian: its speed per unit joint rate)."""
    import pinocchio as pin

    from exo_vsa.safety.cuffs import cuff_frames

    model = exo.model
    data = data if data is not None else model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    v_index = list(exo.v_indices)
    return np.array(
        [
            np.linalg.norm(
                pin.getFrameJacobian(model, data, model.getFrameId(name), pin.LOCAL_WORLD_ALIGNED)[
                    :3, v_index
                ],
                axis=0,
            )
            for name in cuff_frames(exo)
        ]
    )


def _into_stop(exo: Any, log: Any, faults: Sequence[Fault]) -> np.ndarray:
    """Samples where a patient fault's torque drives its joint into the exoskeleton's
    range-of-motion stop: the stop in contact and the patient's torque pointing into it."""
    n = len(log)
    contact = np.zeros(n, dtype=bool)
    t = np.asarray(log.t, dtype=float)
    stop_torque = np.asarray(log.limit_torque, dtype=float) if n else np.zeros((0, 0))
    joints = list(exo.joint_names)
    for fault in faults:
        if fault.kind not in _PATIENT_FAULTS:
            continue
        column = joints.index(fault.joint)
        push = np.array([fault.patient_torque(float(time_s)) for time_s in t])
        # the stop pushes back against the patient: opposite signs
        contact |= (push * stop_torque[:, column]) < 0.0
    return contact


def _limit_flags(run: _Run, counted: bool) -> dict[str, dict[str, bool]]:
    return exceedances(run.counted if counted else run.forces, run.dt)


def _exceeded(flags: dict[str, dict[str, bool]]) -> bool:
    return any(any(kinds.values()) for kinds in flags.values())


def _counted_peaks(run: _Run) -> dict[str, float]:
    return peaks(run.counted)


def _stop_peaks(run: _Run) -> dict[str, float]:
    return {
        name: float(np.max(np.where(run.patient_stop, values, 0.0))) if len(values) else 0.0
        for name, values in run.forces.items()
    }


def peak_bound(off_peak: float) -> float:
    """The highest supervisor-on peak [N] the rule accepts against a supervisor-off peak
    [N]: ``off + max(PEAK_TOLERANCE_N, PEAK_TOLERANCE_FRACTION * off)``."""
    return off_peak + max(PEAK_TOLERANCE_N, PEAK_TOLERANCE_FRACTION * off_peak)


def _round(values: dict[str, float]) -> dict[str, float]:
    return {name: round(value, 1) for name, value in values.items()}


def run_campaign(
    selected: Sequence[Scenario] | None = None,
    settings: SupervisorSettings | None = None,
    progress: Callable[[str], object] | None = None,
) -> list[dict[str, Any]]:
    """Run the scenarios (default: :func:`scenarios`) three ways; one row per scenario
    (:data:`CONTRACT_KEYS` first, then the details)."""
    settings = settings or SupervisorSettings()
    selected = list(selected) if selected is not None else scenarios()
    _, note = supported_variants()
    models: dict[Variant, Any] = {}
    baselines: dict[tuple[Variant, str], tuple[_Run, _Run]] = {}
    rows = []
    for scenario in selected:
        variant = scenario.variant
        if variant not in models:
            models[variant] = load_variant(variant)
        exo = models[variant]
        key = (variant, scenario.task)
        if key not in baselines:
            baselines[key] = (
                _run(exo, scenario.task, None, None),
                _run(exo, scenario.task, None, settings),
            )
        base, base_on = baselines[key]
        faults = [scenario.fault]
        off = _run(exo, scenario.task, faults, None)
        on = _run(exo, scenario.task, faults, settings)
        rows.append(_row(scenario, base, base_on, off, on, note))
        if progress is not None:
            progress(f"{scenario.name}: {rows[-1]['summary']}")
    return rows


#: Checks that report a state the actuator is really in, not a fault: ``deflection_near_stop``
#: (the spring's deflection beyond ``near_stop`` of its stop, reaction ``report``) fires in a
#: run without a fault whenever the task drives a spring that far (assist-reaching reaches
#: 0.90 of the stop). They never count as the detection of a fault (``detected``,
#: ``detection_delay_s`` and ``reaction`` come from the other checks); they are listed as
#: ``warnings`` in the faulted run and ``no_fault_warnings`` in the run without the fault
#: (time, joint, deflection fraction), and are not false detections.
STATE_WARNINGS = ("deflection_near_stop",)


def _detections(events: list[dict[str, Any]], since: float) -> tuple[list[Any], list[Any]]:
    """The supervisor's detections at or after ``since`` [s], split into those of a fault and
    the state warnings (:data:`STATE_WARNINGS`, never a fault's detection), in time order."""
    found = [e for e in events if e["kind"] == "detected" and e["time"] >= since]
    warnings = [e for e in found if e["details"]["check"] in STATE_WARNINGS]
    return [e for e in found if e["details"]["check"] not in STATE_WARNINGS], warnings


def _summary(event: dict[str, Any], detail: str) -> dict[str, Any]:
    """A detection event as a row's entry: time [s], joint, check and one more ``detail``."""
    return {
        "time_s": event["time"],
        "joint": event["joint"],
        "check": event["details"]["check"],
        detail: event["details"][detail],
    }


def _row(
    scenario: Scenario, base: _Run, base_on: _Run, off: _Run, on: _Run, note: str
) -> dict[str, Any]:
    fault = scenario.fault
    detections, fault_warnings = _detections(on.events, fault.start - 1e-9)
    first = detections[0] if detections else None
    false_detections, warnings = _detections(base_on.events, -math.inf)
    counted_on = _counted_peaks(on)
    limit_flags = _limit_flags(on, counted=True)
    base_exceeded = _exceeded(_limit_flags(base, counted=False))
    exceeded = _exceeded(limit_flags)
    # a supervisor-off run that diverged (the arm thrown beyond the simulator's rate limit)
    # has no peak, only the lower bound of its samples before the divergence: the supervised
    # run is then held to the larger of that and the task's own (no-fault) peak
    reference = (
        off.peaks
        if off.completed
        else {name: max(off.peaks[name], base.peaks[name]) for name in off.peaks}
    )
    bounded = all(on.peaks[name] <= peak_bound(reference[name]) for name in on.peaks)
    rule_kept = (not exceeded or base_exceeded) and bounded
    patient_flags = exceedances(on.patient_force, on.dt)
    patient_events = _patient_events(scenario, on)
    row: dict[str, Any] = {
        "scenario": scenario.name,
        "fault": scenario.fault_name,
        "task": scenario.task,
        "detected": first is not None,
        "detection_delay_s": round(first["time"] - fault.start, 4) if first else None,
        "reaction": first["details"]["reaction"] if first else None,
        "cuff_force_peak_N": _round(on.peaks),
        "supervisor_off_peak_N": _round(off.peaks),
        "no_fault_peak_N": _round(base.peaks),
        "limit_exceeded": exceeded,
        "completed": on.completed,
        # details
        "fault_kind": fault.kind,
        "joint": fault.joint,
        "fault_details": fault.describe(),
        "arm": scenario.variant.side,
        "misalignment_m": scenario.variant.misalignment,
        "variant_note": note,
        "detections": [_summary(e, "reaction") for e in detections],
        "warnings": [_summary(e, "value") for e in fault_warnings],
        "counted_peak_N": _round(counted_on),
        "patient_force_N": _round(peaks(on.patient_force)),
        "patient_limit_exceeded": _exceeded(patient_flags),
        "patient_limit_exceeded_detail": patient_flags,
        "patient_into_stop": bool(on.patient_stop.any()),
        "patient_stop_peak_N": _round(_stop_peaks(on)),
        "patient_events": patient_events,
        "peak_bounded": bounded,
        "supervisor_off_peak_is_lower_bound": not off.completed,
        "limit_exceeded_detail": limit_flags,
        "supervisor_off_limit_exceeded": _exceeded(_limit_flags(off, counted=True)),
        # the forces the patient felt, the patient's own included
        "felt_limit_exceeded": _exceeded(_limit_flags(on, counted=False)),
        "supervisor_off_felt_limit_exceeded": _exceeded(_limit_flags(off, counted=False)),
        "no_fault_limit_exceeded": base_exceeded,
        "supervisor_off_completed": off.completed,
        "error": on.error,
        "supervisor_off_error": off.error,
        "no_fault_false_detections": len(false_detections),
        "no_fault_warnings": [_summary(e, "value") for e in warnings],
        "rule_kept": rule_kept,
        "limits_N": {
            name: [CUFF_LIMITS[name].quasi_static, CUFF_LIMITS[name].transient] for name in on.peaks
        },
        "wall_s": round(off.wall_s + on.wall_s, 2),
    }
    row["summary"] = (
        f"detected={row['detected']} delay={row['detection_delay_s']} "
        f"reaction={row['reaction']} on={_short(on.peaks)} off={_short(off.peaks)} "
        f"no-fault={_short(base.peaks)} exceeded={exceeded} rule_kept={rule_kept}"
    )
    return row


def _patient_events(scenario: Scenario, run: _Run) -> list[dict[str, Any]]:
    """The patient's own force as logged events (:class:`SafetyEvent`, kind
    ``"patient_force"``): for each cuff, the first sample where it alone goes above the
    quasi-static limit, and the first above the transient one (time, force, limit)."""
    events = []
    for name, values in run.patient_force.items():
        limit = CUFF_LIMITS[name]
        for kind, value in (("quasi_static", limit.quasi_static), ("transient", limit.transient)):
            above = np.flatnonzero(values > value)
            if len(above):
                k = int(above[0])
                event = SafetyEvent(
                    "patient_force",
                    scenario.fault.joint,
                    float(k * run.dt),  # the log's sample k is at k dt
                    {"cuff": name, "limit": kind, "limit_N": value, "force_N": float(values[k])},
                )
                events.append(event.as_dict())
    return events


def _short(values: dict[str, float]) -> str:
    return "/".join(f"{value:.0f}" for value in values.values())


def markdown(rows: Sequence[dict[str, Any]], wall_s: float | None = None) -> str:
    """``faults.md``: the campaign table (the three peaks of every scenario)."""
    cuffs = list(rows[0]["cuff_force_peak_N"]) if rows else []
    cuff_label = " / ".join(name.replace("_cuff", "") for name in cuffs)
    lines = [
        "# Fault campaign (issue 15)",
        "",
        f"Each scenario: the task without the fault, with the fault and the supervisor off, and "
        f"with the fault and the supervisor on; {DURATION:g} s runs, the fault at "
        f"{FAULT_TIME:g} s (lasting to the end). Cuff forces [N] are {cuff_label}: the "
        "compliant cuffs' spring-damper forces on the arm (`exo_vsa.sim.cuffs`; for a welded "
        "arm, the joint torques over the cuffs' lever arms, `exo_vsa.safety.cuffs`). Limits "
        "(ISO/TS 15066 Annex A): upper arm 150 N quasi-static (> 0.5 s) / 300 N transient, "
        "forearm 160 / 320 N. The peaks are the forces the patient felt. *Patient's own*: the "
        "force a patient fault's torque presses into the cuff that holds the segment it "
        "drives (the torque over that cuff's lever arm about the joint; no reaction of the "
        "exoskeleton takes it away), peak and whether it alone exceeds a limit; *into stop*: "
        "the patient's torque drove the joint into the exoskeleton's range-of-motion stop. "
        "*Counted* and *exceeded* are the supervisor-on run's forces above the patient's own "
        "(all of them without a patient fault). *Rule*: not exceeded unless the no-fault run "
        "already is, and every cuff's peak (on) not above the supervisor-off peak by more "
        f"than the larger of {PEAK_TOLERANCE_N:g} N and {PEAK_TOLERANCE_FRACTION:.0%} (a "
        "supervisor-off run that diverged, marked >=, has only the lower bound of its samples "
        "before the divergence: the peak on is then held to the larger of that and the "
        "no-fault peak).",
        "",
    ]
    notes = {row["variant_note"] for row in rows if row["variant_note"]}
    for note in sorted(notes):
        lines += [f"Variants: {note}.", ""]
    lines += [
        "| scenario | detected | delay [ms] | check -> reaction | peak on [N] | peak off [N] "
        "| peak no-fault [N] | counted on [N] | exceeded (on) | completed | rule "
        "| patient's own [N] | patient's own exceeds | into stop |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        delay = row["detection_delay_s"]
        first = row["detections"][0] if row["detections"] else None
        reaction = f"{first['check']} -> {first['reaction']}" if first else "-"
        own = row["patient_force_N"]
        lines.append(
            "| {scenario} | {det} | {delay} | {reaction} | {on} | {off} | {base} | {counted} | "
            "{exc} | {done} | {rule} | {own} | {own_exc} | {stop} |".format(
                scenario=row["scenario"],
                det="yes" if row["detected"] else "no",
                delay="-" if delay is None else f"{delay * 1e3:.0f}",
                reaction=reaction,
                on=_short(row["cuff_force_peak_N"]),
                off=(">=" if row["supervisor_off_peak_is_lower_bound"] else "")
                + _short(row["supervisor_off_peak_N"]),
                base=_short(row["no_fault_peak_N"]),
                counted=_short(row["counted_peak_N"]),
                exc="yes" if row["limit_exceeded"] else "no",
                done="yes" if row["completed"] else "no",
                rule="kept" if row["rule_kept"] else "BROKEN",
                own=_short(own) if any(own.values()) else "-",
                own_exc="yes" if row["patient_limit_exceeded"] else "no",
                stop="yes" if row["patient_into_stop"] else "no",
            )
        )
    off_exceeded = sum(row["supervisor_off_limit_exceeded"] for row in rows)
    on_exceeded = sum(row["limit_exceeded"] for row in rows)
    detected = sum(row["detected"] for row in rows)
    false = {row["task"]: row["no_fault_false_detections"] for row in rows}
    warned = {row["task"]: len(row["no_fault_warnings"]) for row in rows}
    lines += [
        "",
        f"{len(rows)} scenarios: detected {detected}; a limit exceeded by the counted forces "
        f"with the supervisor off in {off_exceeded}, on in {on_exceeded}; by the forces felt "
        f"(the patient's own included) off in "
        f"{sum(row['supervisor_off_felt_limit_exceeded'] for row in rows)}, on in "
        f"{sum(row['felt_limit_exceeded'] for row in rows)}; rule kept in "
        f"{sum(row['rule_kept'] for row in rows)}; the patient's own force alone exceeds a "
        f"limit in {sum(row['patient_limit_exceeded'] for row in rows)}. "
        "False detections without a fault "
        f"(supervisor on): {false}; state warnings without a fault (a spring really near its "
        f"stop, report only): {warned}.",
    ]
    if wall_s is not None:
        lines.append(f"Campaign wall time: {wall_s:.0f} s.")
    return "\n".join(lines) + "\n"


def write_campaign(
    out_dir: str | Path,
    selected: Sequence[Scenario] | None = None,
    progress: Callable[[str], object] | None = None,
) -> tuple[list[dict[str, Any]], list[Path]]:
    """Run the campaign and write ``out_dir/faults.json`` and ``out_dir/faults.md``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    rows = run_campaign(selected, progress=progress)
    wall = time.perf_counter() - started
    json_path, md_path = out / "faults.json", out / "faults.md"
    clean = [{k: v for k, v in row.items() if k != "summary"} for row in rows]
    json_path.write_text(json.dumps(_jsonable(clean), indent=2, allow_nan=False) + "\n")
    md_path.write_text(markdown(rows, wall))
    return rows, [md_path, json_path]


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {key: _jsonable(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, np.generic):
        return _jsonable(value.item())
    return value


__all__ = [
    "CAMPAIGN_FAULTS",
    "CONTRACT_KEYS",
    "PEAK_TOLERANCE_FRACTION",
    "PEAK_TOLERANCE_N",
    "DURATION",
    "FAULT_KINDS",
    "FAULT_TIME",
    "TASKS",
    "Scenario",
    "Variant",
    "cuff_lever_arms",
    "load_variant",
    "markdown",
    "patient_forces",
    "peak_bound",
    "run_campaign",
    "scenarios",
    "supported_variants",
    "write_campaign",
]
