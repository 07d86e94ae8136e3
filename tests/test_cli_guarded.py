"""Tests of ``exo-vsa demo`` stopped early: Ctrl-C, SIGTERM, an unwritable output folder."""

import signal
import subprocess
import sys
import textwrap

import pytest

from exo_vsa.cli import main
from exo_vsa.sim import SimLog

#: ``exo-vsa demo`` in a child that says "ticking" once 200 ticks are simulated, so the test
#: signals a run in progress (not one still importing) without guessing a delay.
DEMO_CHILD = textwrap.dedent(
    """
    import signal, sys
    signal.signal(signal.SIGINT, signal.default_int_handler)  # a background child ignores it
    from exo_vsa.sim import simulator
    step = simulator.Simulator.step

    def step_and_tell(self):
        step(self)
        if self.tick == 200:
            print("ticking", flush=True)

    simulator.Simulator.step = step_and_tell
    from exo_vsa.cli import main
    sys.exit(main(sys.argv[1:]))
    """
)


@pytest.mark.parametrize(
    ("signum", "exit_code", "reason"),
    [(signal.SIGINT, 130, "SIGINT"), (signal.SIGTERM, 143, "SIGTERM")],
)
def test_signal_mid_run_saves_the_partial_log_and_exits_non_zero(
    tmp_path, signum, exit_code, reason
):
    """Ctrl-C / SIGTERM mid-run: partial log saved incomplete, path on stderr, exit 130 / 143."""
    out = tmp_path / "run"
    child = subprocess.Popen(
        [sys.executable, "-c", DEMO_CHILD, "demo", "transparent", "--duration", "600"]
        + ["--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert child.stdout is not None and child.stdout.readline().strip() == "ticking"
        child.send_signal(signum)
        _, stderr = child.communicate(timeout=300)  # a loaded machine saves slowly
    finally:
        child.kill()
    assert child.returncode == exit_code, stderr
    assert str(out / "log.npz") in stderr and "incomplete" in stderr
    log = SimLog.load(out)
    assert not log.complete and reason in log.metrics["incomplete_reason"]
    assert len(log) >= 200 and log.t[-1] < 600.0


def test_unwritable_out_is_refused_before_running(tmp_path, capsys):
    """--out under a regular file exits 2 naming the folder, before any run."""
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["demo", "transparent", "--out", str(blocker / "out")]) == 2
    err = capsys.readouterr().err
    assert "output folder" in err and str(blocker / "out") in err


def test_unwritable_html_folder_is_refused_before_running(tmp_path, capsys):
    """--html in a folder that cannot be created exits 2 naming it, before any run."""
    blocker = tmp_path / "file"
    blocker.write_text("")
    code = main(["demo", "transparent", "--out", str(tmp_path), "--html", str(blocker / "r.html")])
    assert code == 2 and str(blocker) in capsys.readouterr().err
    assert not (tmp_path / "log.npz").exists()


def test_simulation_error_mid_run_saves_the_partial_log_and_exits_2(tmp_path, capsys, monkeypatch):
    """A SimulationError at tick 50: partial log saved incomplete, its path on stderr, exit 2."""
    from exo_vsa.exceptions import SimulationError
    from exo_vsa.sim import simulator

    step = simulator.Simulator.step

    def step_then_diverge(self):
        if self.tick == 50:
            raise SimulationError("joint 'elbow_flexion' diverged (injected)", "elbow_flexion")
        step(self)

    monkeypatch.setattr(simulator.Simulator, "step", step_then_diverge)
    out = tmp_path / "run"
    assert main(["demo", "transparent", "--duration", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(out / "log.npz") in err and "injected" in err
    log = SimLog.load(out)
    assert len(log) == 50 and not log.complete
    assert log.metrics["incomplete_reason"].startswith("SimulationError: joint 'elbow_flexion'")
