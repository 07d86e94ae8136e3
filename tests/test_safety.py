"""Fault injection, the safety supervisor, the cuff-force estimate and the fault campaign."""

from __future__ import annotations

import json

import numpy as np
import pytest

from exo_vsa.cli import main
from exo_vsa.exceptions import ParameterError
from exo_vsa.robot import load_exoskeleton
from exo_vsa.safety import Fault, SafetyEvent, SupervisorSettings
from exo_vsa.safety.campaign import (
    CAMPAIGN_FAULTS,
    CONTRACT_KEYS,
    PEAK_TOLERANCE_FRACTION,
    PEAK_TOLERANCE_N,
    Variant,
    cuff_lever_arms,
    load_variant,
    patient_forces,
    peak_bound,
    run_campaign,
    scenarios,
)
from exo_vsa.safety.cuffs import cuff_force_map, cuff_frames, exceedances
from exo_vsa.sim import SimSettings, Simulator, simulate
from exo_vsa.sim.log import SimLog
from exo_vsa.tasks import AssistReachingTask, PassiveROMTask


@pytest.fixture(scope="module")
def exo():  # noqa: ANN201
    """The packaged exoskeleton with the default patient's arm."""
    return load_exoskeleton()


@pytest.fixture(scope="module")
def campaign_rows():  # noqa: ANN201
    """A fast subset of the campaign on passive-rom (three runs each, shared baseline)."""
    kinds = [
        "encoder_dropout",
        "encoder_nan",
        "motor_power_loss",
        "command_jitter",
        "patient_spasm",
    ]
    return {row["fault"]: row for row in run_campaign(scenarios(kinds, ["passive-rom"]))}


def test_fault_refuses_unknown_kind_and_joint(exo):  # noqa: ANN001
    """An unknown fault kind or joint is refused with the valid choices in the message."""
    with pytest.raises(ParameterError, match="encoder_dropout"):
        Fault("gremlin", "elbow_flexion", 0.1)
    with pytest.raises(ParameterError, match="elbow_flexion"):
        simulate(exo, PassiveROMTask(), 0.01, faults=[Fault("encoder_nan", "knee", 0.0)])


def test_no_fault_and_empty_schedule_are_the_plain_run(exo):  # noqa: ANN001
    """Without faults or supervisor the run is the plain simulator's, to the last bit."""
    settings = SimSettings(progress=False)
    plain = simulate(exo, PassiveROMTask(), 0.2, settings=settings)
    empty = simulate(exo, PassiveROMTask(), 0.2, settings=settings, faults=[])
    np.testing.assert_array_equal(plain.q, empty.q)
    assert plain.metrics["events"] == []


def test_events_are_typed_and_survive_save_and_load(exo, tmp_path):  # noqa: ANN001
    """Fault start/end and detections are SafetyEvents in metrics['events'], JSON round-trip."""
    faults = [Fault("encoder_nan", "elbow_flexion", 0.1, duration=0.05)]
    log = simulate(
        exo,
        PassiveROMTask(),
        0.3,
        settings=SimSettings(progress=False),
        faults=faults,
        supervisor=SupervisorSettings(),
    )
    kinds = [event["kind"] for event in log.metrics["events"]]
    assert kinds[0] == "fault_start" and "fault_end" in kinds and "detected" in kinds
    log.save(tmp_path)
    loaded = SimLog.load(tmp_path)
    events = [SafetyEvent.from_dict(e) for e in loaded.metrics["events"]]
    assert events[0] == SafetyEvent.from_dict(log.metrics["events"][0])
    assert events[0].joint == "elbow_flexion" and events[0].time == pytest.approx(0.1)


def test_cuff_map_reproduces_the_joint_torques(exo):  # noqa: ANN001
    """Away from the shoulder's gimbal lock, the cuff wrenches of the least-norm estimate
    produce the joint torques they were estimated from (J^T w = tau), and a pure elbow torque
    loads the forearm cuff by at least torque / lever arm."""
    assert cuff_frames(exo) == ("upper_arm_cuff", "forearm_cuff")
    rng = np.random.default_rng(3)
    q = np.array([0.3, 0.6, 0.2, 1.2])
    force_map = cuff_force_map(exo, q)
    torque = rng.normal(size=4) * 10.0
    pseudo_inverse = np.linalg.pinv(force_map)  # the torque-of-wrench matrix, back
    np.testing.assert_allclose(pseudo_inverse @ (force_map @ torque), torque, atol=1e-9)
    elbow = force_map @ np.array([0.0, 0.0, 0.0, 10.0])
    assert np.linalg.norm(elbow[6:]) >= 10.0 / 0.25


def test_exceedance_rules():
    """Quasi-static: above the limit for > 0.5 s; transient: any sample above twice it."""
    dt = 1e-3
    forces = {"forearm_cuff": np.r_[np.full(400, 200.0), np.zeros(10), np.full(400, 200.0)]}
    assert exceedances(forces, dt)["forearm_cuff"] == {"quasi_static": False, "transient": False}
    forces = {"forearm_cuff": np.r_[np.full(600, 200.0), [330.0]]}
    assert exceedances(forces, dt)["forearm_cuff"] == {"quasi_static": True, "transient": True}


def test_supervisor_has_no_false_detection_without_a_fault(campaign_rows):  # noqa: ANN001
    """The task without a fault, supervisor on, trips no check."""
    assert {row["no_fault_false_detections"] for row in campaign_rows.values()} == {0}


@pytest.mark.parametrize(
    ("fault", "reaction"),
    [
        ("encoder_dropout", "estimate"),
        ("encoder_nan", "estimate"),
        ("motor_power_loss", "hold"),
        ("command_jitter", "report"),
    ],
)
def test_supervisor_detects_reacts_and_bounds_the_cuff_forces(campaign_rows, fault, reaction):  # noqa: ANN001
    """Each fault is detected within 50 ms with its documented reaction; with the supervisor on
    no body-region limit is exceeded, and no cuff's peak is above the supervisor-off peak by
    more than the stated numerical tolerance (``peak_bound``)."""
    row = campaign_rows[fault]
    assert row["detected"] and row["detection_delay_s"] <= 0.05
    assert row["reaction"] == reaction
    assert row["completed"] and not row["limit_exceeded"]
    for cuff, peak in row["cuff_force_peak_N"].items():
        assert peak <= peak_bound(row["supervisor_off_peak_N"][cuff])
    assert row["rule_kept"]


def test_peak_tolerance_is_the_larger_of_half_a_newton_and_one_percent():
    """The rule's tolerance: 0.5 N below 50 N, 1 % above."""
    assert (PEAK_TOLERANCE_N, PEAK_TOLERANCE_FRACTION) == (0.5, 0.01)
    assert peak_bound(10.0) == pytest.approx(10.5)
    assert peak_bound(400.0) == pytest.approx(404.0)


def test_push_on_the_misaligned_arm_is_not_an_output_encoder_fault():
    """The 100 N·m push on the 2 cm misaligned left arm (assist-reaching) throws the elbow
    faster than the tolerance per step (21 rad/s: 0.021 rad a tick): the tachometer's
    integral the output-encoder check compares a reading with is the link's angle at that
    reading's tick (within a quarter of the tolerance), and the push is detected as the
    spring nearing its stop and as a cuff force, never as a faulty output encoder."""
    exo, settings = load_variant(Variant("left", 0.02)), SupervisorSettings()
    push = CAMPAIGN_FAULTS["patient_push"]
    sim = Simulator(
        exo,
        AssistReachingTask(),
        settings=SimSettings(progress=False),
        duration=1.2,
        faults=[push],
        supervisor=settings,
    )
    supervisor = sim.supervisor
    assert supervisor is not None
    elbow = exo.joint_names.index("elbow_flexion")
    q_index, v_index = exo.q_indices[elbow], exo.v_indices[elbow]
    read_at = []  # the link's angle at each tick, when its encoder is read [rad]
    gap, speed = 0.0, 0.0  # [rad], [rad/s]
    while sim.t < 1.2 - 0.5 * sim.dt:
        read_at.append(float(sim.q[q_index]))
        sim.step()
        if sim.t > push.start:
            # this tick's check compared the last tick's reading with q_read
            q_read = float(supervisor.supervised[elbow]["q_read"])
            gap = max(gap, abs(q_read - read_at[-2]))
            speed = max(speed, abs(float(sim.v[v_index])))
    assert speed * sim.dt > settings.tachometer_tolerance  # a tick-old integral would trip
    assert gap < 0.25 * settings.tachometer_tolerance
    detections = [e for e in sim.events if e.kind == "detected" and e.time >= push.start]
    assert detections and all(e.details["check"] != "output_encoder" for e in detections)
    first = detections[0]
    assert (first.joint, first.details["check"]) == ("elbow_flexion", "deflection_near_stop")
    assert "cuff_force" in {e.details["check"] for e in detections}


@pytest.fixture(scope="module")
def misaligned_rows():  # noqa: ANN201
    """A representative subset on the 2 cm misaligned left arm: output-encoder, motor-side,
    driver, command-path and allocator faults and the spasm on assist-reaching (joints the
    patient leads), and the output- and motor-encoder faults on passive-rom (joints that drive
    the patient: the unsupervised faults froze the elbow there, below the task's own forces)."""
    variant = [Variant("left", 0.02)]
    kinds = [
        "encoder_stuck",
        "motor_encoder_dropout",
        "current_saturation",
        "command_latency",
        "allocator_timeout",
        "patient_spasm",
    ]
    chosen = scenarios(kinds, ["assist-reaching"], variant)
    chosen += scenarios(["encoder_nan", "motor_encoder_dropout"], ["passive-rom"], variant)
    return {(row["fault"], row["task"]): row for row in run_campaign(chosen)}


def test_rule_holds_on_a_misaligned_arm(misaligned_rows):  # noqa: ANN001
    """On the misaligned arm every fault is detected, the run completes, and no cuff's peak
    with the supervisor on is above the supervisor-off peak (within the tolerance) and no
    limit is exceeded beyond the patient's own force; no false detection without a fault."""
    for row in misaligned_rows.values():
        assert row["detected"] and row["completed"], row["scenario"]
        assert not row["limit_exceeded"], row["scenario"]
        for cuff, peak in row["cuff_force_peak_N"].items():
            assert peak <= peak_bound(row["supervisor_off_peak_N"][cuff]), row["scenario"]
        assert row["no_fault_false_detections"] == 0
        for warning in row["no_fault_warnings"]:  # a state warning is true: the spring is there
            assert warning["check"] == "deflection_near_stop"
            assert abs(warning["value"]) > SupervisorSettings().near_stop


def test_motor_side_fault_reaction_follows_who_leads(misaligned_rows):  # noqa: ANN001
    """A motor-encoder fault holds the last trusted currents on a joint driving the patient
    (passive-rom, 3000 N·m/rad) and ramps them to zero on one the patient leads
    (assist-reaching); an output-encoder fault takes the motor-side estimate on both."""
    assert misaligned_rows[("motor_encoder_dropout", "passive-rom")]["reaction"] == (
        "hold_currents"
    )
    assert misaligned_rows[("motor_encoder_dropout", "assist-reaching")]["reaction"] == "ramp"
    assert misaligned_rows[("encoder_nan", "passive-rom")]["reaction"] == "estimate"
    assert misaligned_rows[("encoder_stuck", "assist-reaching")]["reaction"] == "estimate"


def test_patient_force_is_the_torque_over_the_cuff_lever(exo):  # noqa: ANN001
    """The patient's own force of an elbow spasm is its torque over the forearm cuff's
    distance from the elbow axis, the distance computed independently from the frame
    placements (the cuff's origin to the joint's axis line); zero before the onset and on the
    upper-arm cuff."""
    import pinocchio as pin

    fault = Fault("patient_spasm", "elbow_flexion", 0.1)
    q = pin.neutral(exo.model)
    q[list(exo.q_indices)] = [0.3, 0.5, 0.1, 1.0]
    t = np.arange(0.0, 0.4, 1e-3)

    class _Log:
        """A log of the fields patient_forces reads."""

        def __init__(self) -> None:
            self.t, self.q = t, np.tile(q, (len(t), 1))

        def __len__(self) -> int:
            return len(t)

    forces = patient_forces(exo, _Log(), [fault])
    model, data = exo.model, exo.model.createData()
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    elbow = model.getJointId("elbow_flexion")
    placement = data.oMi[elbow]
    axis = placement.rotation @ np.asarray(model.joints[elbow].extract().axis)  # unit, world
    offset = data.oMf[model.getFrameId("forearm_cuff")].translation - placement.translation
    lever = np.linalg.norm(offset - (offset @ axis) * axis)
    assert cuff_lever_arms(exo, q)[1, 3] == pytest.approx(lever, rel=1e-9)
    held = t >= 0.1 + 0.1  # after the 0.1 s rise
    np.testing.assert_allclose(forces["forearm_cuff"][held], 60.0 / lever, rtol=1e-9)
    assert not forces["forearm_cuff"][t < 0.1].any() and not forces["upper_arm_cuff"].any()


def test_patient_torque_rises_as_a_raised_cosine():
    """A patient fault's torque: 0 at the onset, half at half the rise, the size after it, 0
    after the end; other kinds add none."""
    push = Fault("patient_push", "elbow_flexion", 1.0, duration=1.0, magnitude=80.0)
    assert push.patient_torque(1.0) == 0.0
    assert push.patient_torque(1.025) == pytest.approx(40.0)
    assert push.patient_torque(1.5) == 80.0 and push.patient_torque(2.5) == 0.0
    assert Fault("encoder_nan", "elbow_flexion", 0.0).patient_torque(1.0) == 0.0


def test_spasm_is_reported_as_the_patients_force(campaign_rows):  # noqa: ANN001
    """The 60 N·m spasm on passive-rom: the supervisor yields, the patient's own force alone
    exceeds the forearm's transient limit (60 N·m over a 0.15 m lever, about 390 N) and is
    reported with its events; the force above it is not counted as exceeding a limit, and
    the peak is not above the unsupervised one."""
    row = campaign_rows["patient_spasm"]
    assert row["reaction"] == "yield"
    assert row["patient_limit_exceeded"]
    assert 300.0 < row["patient_force_N"]["forearm_cuff"] < 450.0
    events = {(e["details"]["cuff"], e["details"]["limit"]) for e in row["patient_events"]}
    assert ("forearm_cuff", "transient") in events
    assert not row["limit_exceeded"] and row["rule_kept"]
    assert row["cuff_force_peak_N"]["forearm_cuff"] > row["patient_force_N"]["forearm_cuff"]
    assert all(d["check"] != "output_encoder" for d in row["detections"])


def test_output_encoder_faults_stop_the_exercise_below_the_no_fault_forces(campaign_rows):  # noqa: ANN001
    """On passive-rom every joint drives the patient: after an output-encoder fault the
    exercise comes to rest on the motor-side estimate, so no cuff's peak is above the run
    without the fault (and none above the unsupervised run's, 2-3 times higher)."""
    for fault in ("encoder_dropout", "encoder_nan"):
        row = campaign_rows[fault]
        for cuff, peak in row["cuff_force_peak_N"].items():
            assert peak <= peak_bound(row["no_fault_peak_N"][cuff])


def test_controlled_stop_decelerates_the_driving_joints_without_a_step(exo):  # noqa: ANN001
    """After a detection on passive-rom (3000 N·m/rad: every joint drives) the equilibria
    glide to rest: no tick moves them more than the task's own motion did before, after five
    stop time constants they move under 1 % of that, and the task's reference goes on."""
    settings = SupervisorSettings()
    log = simulate(
        exo,
        PassiveROMTask(),
        2.0,
        settings=SimSettings(progress=False),
        faults=[Fault("encoder_nan", "elbow_flexion", 1.0)],
        supervisor=settings,
    )
    t, q_eq, q_ref = np.asarray(log.t), np.asarray(log.q_eq), np.asarray(log.q_ref)
    detected = next(e["time"] for e in log.metrics["events"] if e["kind"] == "detected")
    step = np.abs(np.diff(q_eq, axis=0)).max(axis=1)
    before = step[(t[1:] > detected - 0.1) & (t[1:] < detected)].max()
    assert before > 0.0
    assert step[t[1:] >= detected].max() <= before * 1.01
    assert step[t[1:] >= detected + 5.0 * settings.stop_time].max() < 0.01 * before
    moving = np.abs(np.diff(q_ref, axis=0)).max(axis=1)
    assert moving[t[1:] >= detected + 5.0 * settings.stop_time].max() > 0.5 * before


def test_cli_writes_both_files_with_the_contract_keys(tmp_path):  # noqa: ANN001
    """``exo-vsa faults --quick --out DIR`` writes faults.md and faults.json (the contract)."""
    assert main(["faults", "--quick", "--out", str(tmp_path)]) == 0
    rows = json.loads((tmp_path / "faults.json").read_text())
    assert len(rows) == 2
    for row in rows:
        assert list(row)[: len(CONTRACT_KEYS)] == list(CONTRACT_KEYS)
        for key in ("cuff_force_peak_N", "supervisor_off_peak_N", "no_fault_peak_N"):
            assert set(row[key]) == {"upper_arm_cuff", "forearm_cuff"}
    table = (tmp_path / "faults.md").read_text()
    assert "| scenario |" in table and rows[0]["scenario"] in table


def test_variant_labels():
    """Variant labels name the side and the misalignment."""
    assert Variant().label == "right" and Variant("left", 0.02).label == "left+2cm"
