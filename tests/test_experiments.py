"""Tests of exo_vsa.experiments and ``exo-vsa reproduce``: keys, figures, the paper's values."""

import json
import math

import pytest

from exo_vsa.cli import main
from exo_vsa.experiments import paper


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    """Run ``exo-vsa reproduce --out DIR`` once (about 6 s)."""
    directory = tmp_path_factory.mktemp("reproduce")
    assert main(["reproduce", "--out", str(directory)]) == 0
    return directory, json.loads((directory / "metrics.json").read_text())


def test_metrics_json_has_exactly_the_issue_keys(reproduced):
    """metrics.json has the issue's keys, nested exactly, and a PNG per experiment."""
    directory, metrics = reproduced
    assert list(metrics) == [
        "stiffness_law",
        "calibration",
        "stiffness_regulation",
        "torque_control",
        "decoupling",
        "load_sharing",
        "nominal",
    ]
    assert set(metrics["stiffness_law"]) == {"at_30mm_Nm_per_deg", "at_45mm_Nm_per_deg"}
    assert set(metrics["calibration"]) == {
        "pivot_mm",
        "fitted_Nm_per_deg",
        "model_Nm_per_deg",
        "max_rel_error",
    }
    assert set(metrics["stiffness_regulation"]) == {"sine_rms_error_mm", "step_rise_time_s"}
    for name, pivot in (("low", 30), ("high", 45)):
        entry = metrics["torque_control"][name]
        assert set(entry) == {
            "pivot_mm",
            "sine_rms_error_Nm",
            "step_rise_time_s",
            "step_fall_time_s",
        }
        assert entry["pivot_mm"] == pivot
    for name in ("dso_vsa", "coupled"):
        assert set(metrics["decoupling"][name]) == {"pivot_std_mm", "torque_rms_error_Nm"}
    assert set(metrics["load_sharing"]) == {"ring_to_sun_torque_ratio"}
    assert set(metrics["nominal"]) == {"torque_Nm", "speed_rpm"}
    for figure in metrics:  # one PNG per experiment, named after its key
        assert (directory / f"{figure}.png").stat().st_size > 10_000


def test_reproduced_values_match_the_paper(reproduced):
    """Stiffness law check values, 2:1 share, 55.7 N·m, 43 rpm; decoupled pivot stays put."""
    _, m = reproduced
    assert m["stiffness_law"]["at_30mm_Nm_per_deg"] == pytest.approx(0.321, rel=0.01)
    assert m["stiffness_law"]["at_45mm_Nm_per_deg"] == pytest.approx(2.888, rel=0.01)
    assert m["calibration"]["pivot_mm"] == pytest.approx([5.0 * k for k in range(11)])
    assert 0.0 < m["calibration"]["max_rel_error"] < 0.02
    assert m["load_sharing"]["ring_to_sun_torque_ratio"] == pytest.approx(2.0, rel=0.01)
    assert m["nominal"]["torque_Nm"] == pytest.approx(55.7, rel=0.01)
    assert m["nominal"]["speed_rpm"] == pytest.approx(43.0, rel=0.01)
    decoupling = m["decoupling"]
    assert decoupling["dso_vsa"]["pivot_std_mm"] < 0.1 * decoupling["coupled"]["pivot_std_mm"]
    for entry in m["torque_control"].values():
        assert 0.0 < entry["step_rise_time_s"] < 0.5
        assert 0.0 < entry["step_fall_time_s"] < 0.5
        assert entry["sine_rms_error_Nm"] < 0.7  # 10 % of the 7 N·m amplitude
    regulation = m["stiffness_regulation"]
    assert regulation["step_rise_time_s"] == pytest.approx(0.82, rel=0.03)
    assert regulation["sine_rms_error_mm"] < 1.0  # 2.6 mm before the feed-forward (issue 13)


def test_reproduce_md_sets_each_experiment_against_table_i(reproduced):
    """reproduce.md has a row per figure with Table I beside the simulated value."""
    directory, _ = reproduced
    text = (directory / "reproduce.md").read_text()
    rows = [line for line in text.splitlines() if line.startswith("| ")]
    table_i = [row for row in rows if "| Table I |" in row]
    assert len(table_i) == 3  # nominal torque, nominal speed, stiffness variation time
    assert any("55.7 | 55.7" in row for row in table_i)
    assert any("rise time (90 %)" in row and "| 0.82 |" in row for row in table_i)
    experiments = {row.split("|")[1].strip() for row in rows[1:]}
    assert {"calibration", "decoupling", "load sharing", "nominal"} <= experiments


def test_step_rise_is_the_papers_stiffness_variation_time():
    """The closed-loop 0 -> 60 mm step's 90 % rise time is 0.82 s (Table I) within 3 %, the
    internal gear stays still and the pivot reaches the travel end without slamming it."""
    _, series = paper.stiffness_regulation(duration=1.0)
    step = series["step"]
    rise = paper.crossing_time(step.time, step.pivot, 0.1, 0.9 * 0.060)
    assert rise == pytest.approx(0.82, rel=0.03)
    assert abs(step.theta_pos).max() < 1e-4  # a pure stiffness change: theta_pos still
    assert step.pivot.max() <= 0.060 + 1e-9
    assert not step.contact.any()


def test_stroke_sine_is_tracked():
    """The 0.5 Hz, 30 mm stroke sine (pivot gear at pi rad/s) is tracked with the pivot
    feed-forward: < 1 mm RMS (2.6 mm without), and it is the feed-forward that does it."""
    from dataclasses import replace

    from exo_vsa.actuator.controller import CascadeGains

    metrics, _ = paper.stiffness_regulation(duration=3.0)
    assert metrics["stiffness_regulation"]["sine_rms_error_mm"] < 1.0
    off = replace(CascadeGains(), pivot_feedforward=0.0)
    metrics_off, _ = paper.stiffness_regulation(duration=3.0, gains=off)
    assert metrics_off["stiffness_regulation"]["sine_rms_error_mm"] > 2.0


def test_crossing_time_definition():
    """Rise time is from the step to the first crossing of the level; NaN if never."""
    import numpy as np

    time = np.linspace(0.0, 1.0, 11)
    signal = np.clip(time - 0.2, 0.0, None)
    assert paper.crossing_time(time, signal, 0.2, 0.45) == pytest.approx(0.5)
    assert math.isnan(paper.crossing_time(time, signal, 0.2, 5.0))
