"""Fault injection, the safety supervisor, the cuff-force estimate and the fault campaign."""

from __future__ import annotations

import json

import numpy as np
import pytest

from exo_vsa.cli import main
from exo_vsa.exceptions import ParameterError
from exo_vsa.robot import load_exoskeleton
from exo_vsa.safety import Fault, SafetyEvent, SupervisorSettings
from exo_vsa.safety.campaign import CONTRACT_KEYS, Variant, run_campaign, scenarios
from exo_vsa.safety.cuffs import cuff_force_map, cuff_frames, exceedances
from exo_vsa.sim import SimSettings, simulate
from exo_vsa.sim.log import SimLog
from exo_vsa.tasks import PassiveROMTask


@pytest.fixture(scope="module")
def exo():  # noqa: ANN201
    """The packaged exoskeleton with the default patient's arm."""
    return load_exoskeleton()


@pytest.fixture(scope="module")
def campaign_rows():  # noqa: ANN201
    """A fast subset of the campaign on passive-rom (three runs each, shared baseline)."""
    kinds = ["encoder_dropout", "encoder_nan", "motor_power_loss", "command_jitter"]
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
    no body-region limit is exceeded, and no cuff's peak is far above the supervisor-off peak
    (within 1 N on the welded arm; with the compliant cuffs the NaN encoder's estimate and the
    lost motor's hold measured up to 8.4 N and 1.6 N above it, far below every limit: the
    supervisor's reactions were tuned on the welded arm, a known gap of issue 15)."""
    row = campaign_rows[fault]
    assert row["detected"] and row["detection_delay_s"] <= 0.05
    assert row["reaction"] == reaction
    assert row["completed"] and not row["limit_exceeded"]
    for cuff, peak in row["cuff_force_peak_N"].items():
        assert peak <= row["supervisor_off_peak_N"][cuff] + 10.0


def test_output_encoder_faults_leave_the_no_fault_forces(campaign_rows):  # noqa: ANN001
    """On the motor-side estimate the joint renders the task's impedance: the cuff peaks stay
    within 2 N of the run without the fault (they were 2-3 times higher unsupervised)."""
    for fault in ("encoder_dropout", "encoder_nan"):
        row = campaign_rows[fault]
        for cuff, peak in row["cuff_force_peak_N"].items():
            assert abs(peak - row["no_fault_peak_N"][cuff]) < 2.0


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
