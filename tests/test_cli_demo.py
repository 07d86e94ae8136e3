"""Tests of ``exo-vsa demo``: outputs written, task list, bad input refused."""

import json

import pytest

from exo_vsa.cli import main
from exo_vsa.tasks import TASKS

CONTRACT_IDS = {"passive-rom", "assist-reaching", "haptic-tunnel", "resistive", "transparent"}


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
    for name in ("joints", "stiffness", "torques", "interaction", "allocator", "hand"):
        assert (tmp_path / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    assert html.read_text().count("<script") >= 1
    assert "wrote" in capsys.readouterr().out


def test_unknown_task_and_bad_patient_are_refused(tmp_path, capsys):
    """An unknown task id or an out-of-range height exits 2 with a message naming it."""
    assert main(["demo", "no-such-task", "--out", str(tmp_path)]) == 2
    assert "no-such-task" in capsys.readouterr().err
    assert main(["demo", "transparent", "--height", "9", "--out", str(tmp_path)]) == 2
    assert "height" in capsys.readouterr().err
