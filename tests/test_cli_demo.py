"""Tests of ``exo-vsa demo``: outputs written, task list, bad input refused."""

import json
import os

import pytest

from exo_vsa.cli import main
from exo_vsa.cli.demo_cmd import _output_jobs as demo_cmd_output_jobs
from exo_vsa.tasks import TASKS

CONTRACT_IDS = {"passive-rom", "assist-reaching", "haptic-tunnel", "resistive", "transparent"}


def _assert_plots_and_replay(folder, html):
    """The run's six main plots are PNG files in ``folder`` and ``html`` holds a replay."""
    for name in ("joints", "stiffness", "torques", "interaction", "allocator", "hand"):
        assert (folder / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    assert html.read_text().count("<script") >= 1


def test_list_shows_the_contract_ids(capsys):
    """--list prints every task id of the contract."""
    assert main(["demo", "--list"]) == 0
    out = capsys.readouterr().out
    assert set(TASKS) >= CONTRACT_IDS
    for name in CONTRACT_IDS:
        assert name in out


def test_demo_writes_log_metrics_plots_and_replay(tmp_path, capsys):
    """A short run writes log.npz, metrics.json (strict JSON), six plots and an HTML replay."""
    html = tmp_path / "replay.html"
    code = main(
        [
            "demo",
            "assist-reaching",
            "--duration",
            "0.5",
            "--height",
            "1.8",
            "--mass",
            "80",
            "--impairment",
            "0.3",
            "--out",
            str(tmp_path),
            "--html",
            str(html),
        ]
    )
    assert code == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["task"] == "assist-reaching" and metrics["duration_s"] == pytest.approx(0.5)
    assert (tmp_path / "log.npz").stat().st_size > 1000
    _assert_plots_and_replay(tmp_path, html)
    captured = capsys.readouterr()
    assert "wrote" in captured.err and "wrote" not in captured.out  # progress on stderr


def test_demo_prints_a_table_in_clinical_units_with_the_tasks_own_results(tmp_path, capsys):
    """The summary is in mm, deg, N·m and includes the task's metrics (ROM reached)."""
    assert main(["demo", "passive-rom", "--duration", "0.3", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "tracking rms hand" in out and " mm" in out and " N·m" in out
    assert "rom achieved" in out and " deg" in out  # the task's own result
    assert "_rad" not in out  # no SI keys: converted at the edge
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    hand_mm = 1e3 * metrics["tracking_rms_hand_m"]
    assert f"{hand_mm:.3g}" in out


def test_demo_json_is_the_metrics_and_nothing_else(tmp_path, capsys):
    """--json prints valid strict JSON (the metrics) on stdout; messages go to stderr."""
    assert main(["demo", "resistive", "--duration", "0.2", "--json", "--out", str(tmp_path)]) == 0
    captured = capsys.readouterr()
    metrics = json.loads(captured.out, parse_constant=lambda name: pytest.fail(name))
    assert metrics["task"] == "resistive" and "work_against_resistance_J" in metrics
    assert "wrote" in captured.err


def test_demo_without_a_task_prints_the_list_and_exits_2(capsys):
    """demo with no task name: a message and the task list on stderr, exit code 2."""
    assert main(["demo"]) == 2
    captured = capsys.readouterr()
    assert "give a task name" in captured.err and captured.out == ""
    assert all(name in captured.err for name in CONTRACT_IDS)


def test_unknown_task_and_bad_patient_are_refused(tmp_path, capsys):
    """An unknown task id or an out-of-range height exits 2 with a message naming it."""
    assert main(["demo", "no-such-task", "--out", str(tmp_path)]) == 2
    assert "no-such-task" in capsys.readouterr().err
    assert main(["demo", "transparent", "--height", "9", "--out", str(tmp_path)]) == 2
    assert "height" in capsys.readouterr().err


def test_demo_report_writes_one_page_and_keeps_outputs_in_one_folder(tmp_path, capsys):
    """--report FILE: the page holds the metrics, the plots (with the actuator's) and the
    replay; the replay and the plots sit in the --out folder."""
    report = tmp_path / "report.html"
    code = main(
        [
            "demo",
            "transparent",
            "--duration",
            "0.3",
            "--out",
            str(tmp_path),
            "--report",
            str(report),
        ]
    )
    assert code == 0
    page = report.read_text()
    assert (tmp_path / "replay.html").is_file() and "<iframe" in page
    for name in ("joints.png", "hand_path.png", "torque_speed.png", "torque_bode.png"):
        assert (tmp_path / name).is_file() and f"<b>{name}</b>" in page
    assert "interaction torque rms" in page and "N·m" in page
    assert "wrote" in capsys.readouterr().err


def test_a_long_run_hands_its_saved_log_to_the_workers(tmp_path, monkeypatch):
    """Beyond ``HANDOVER_LIMIT`` the workers read the saved log.npz (not a pickled copy):
    the same outputs, and no temporary file is left beside them."""
    from exo_vsa.cli import demo_cmd

    monkeypatch.setattr(demo_cmd, "HANDOVER_LIMIT", 0.1)
    html = tmp_path / "replay.html"
    code = main(
        [
            "demo",
            "assist-reaching",
            "--duration",
            "0.3",
            "--out",
            str(tmp_path),
            "--html",
            str(html),
        ]
    )
    assert code == 0
    _assert_plots_and_replay(tmp_path, html)
    assert not list(tmp_path.glob(".*.tmp"))


_TEST_PROCESS = os.getpid()


def _die(*args):
    """Stands in for the demo's job builder: in a worker it exits as if killed (this process,
    which builds the jobs too to re-run a failed one, gets the real ones)."""
    if os.getpid() != _TEST_PROCESS:
        os._exit(9)
    return demo_cmd_output_jobs(*args)


def test_a_dead_output_worker_is_a_typed_error(tmp_path, monkeypatch, capsys):
    """An output worker that dies ends the demo with the typed OutputError (exit code 2, the
    log saved), not a traceback."""
    from exo_vsa.cli import demo_cmd

    monkeypatch.setattr(demo_cmd, "_output_jobs", _die)
    code = main(["demo", "assist-reaching", "--duration", "0.2", "--out", str(tmp_path)])
    assert code == 2
    assert "plots and replay were not all written" in capsys.readouterr().err
    assert (tmp_path / "log.npz").exists() and (tmp_path / "metrics.json").exists()
