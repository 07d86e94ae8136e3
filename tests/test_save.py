"""Tests of ``run_and_save``: a run's log is saved however it ends, marked incomplete if early."""

import pytest
from _sim_tasks import Free

from exo_vsa.exceptions import OutputError, SimulationError
from exo_vsa.robot import load_exoskeleton
from exo_vsa.sim import SimLog, SimSettings, Simulator
from exo_vsa.sim.save import run_and_save
from exo_vsa.tasks import TASKS


@pytest.fixture(scope="module")
def exo():
    """The default exoskeleton with its 50th-percentile patient."""
    return load_exoskeleton()


def test_complete_run_is_saved_complete(exo, tmp_path):
    """A run that reaches its end is saved and loads as complete."""
    sim = Simulator(exo, TASKS["transparent"](), duration=0.05)
    log = run_and_save(sim, 0.05, tmp_path)
    back = SimLog.load(tmp_path)
    assert back.complete and len(back) == len(log) == 50


def test_simulation_error_saves_the_partial_log(exo, tmp_path):
    """A diverging run saves its partial log, marked incomplete with the error, then raises."""
    settings = SimSettings(actuators=False, limits=False, max_speed=0.5)
    sim = Simulator(exo, Free([0.3, 0.4, 0.2, 0.5]), settings=settings, duration=2.0)
    with pytest.raises(SimulationError) as info:
        run_and_save(sim, 2.0, tmp_path / "run")
    assert info.value.saved_to == tmp_path / "run"
    back = SimLog.load(tmp_path / "run")
    assert not back.complete and len(back) == sim.tick > 0
    assert back.metrics["incomplete_reason"].startswith("SimulationError: ")


def test_interrupt_saves_the_ticks_done_so_far(exo, tmp_path):
    """A KeyboardInterrupt mid-run saves the finished ticks, marked incomplete, then re-raises."""

    def interrupt_at_tick_30(t, q, extras):
        if t >= 0.030 - 1e-9:
            raise KeyboardInterrupt

    sim = Simulator(exo, TASKS["transparent"](), duration=1.0, on_tick=interrupt_at_tick_30)
    with pytest.raises(KeyboardInterrupt) as info:
        run_and_save(sim, 1.0, tmp_path)
    assert info.value.saved_to == tmp_path
    back = SimLog.load(tmp_path)
    assert len(back) == 30 and not back.complete
    assert "SIGINT" in back.metrics["incomplete_reason"]


def test_unwritable_output_is_refused_before_the_first_tick(exo, tmp_path):
    """An output path under a regular file is an OutputError, and no tick was run."""
    blocker = tmp_path / "file"
    blocker.write_text("")
    sim = Simulator(exo, TASKS["transparent"](), duration=0.05)
    with pytest.raises(OutputError, match="file"):
        run_and_save(sim, 0.05, blocker / "out")
    assert sim.tick == 0


def test_simulate_out_dir_saves_the_partial_log_on_simulation_error(exo, tmp_path):
    """simulate(out_dir=...) that diverges leaves its partial log, marked incomplete."""
    from exo_vsa.sim import simulate

    settings = SimSettings(actuators=False, limits=False, max_speed=0.5)
    with pytest.raises(SimulationError):
        simulate(exo, Free([0.3, 0.4, 0.2, 0.5]), 2.0, settings=settings, out_dir=tmp_path)
    assert not SimLog.load(tmp_path).complete


def test_before_save_sees_the_log_before_it_is_saved_and_cannot_lose_it(exo, tmp_path):
    """The hook gets the completed log before log.npz exists; a hook that raises still leaves
    the log saved, and its error is raised."""
    seen = []

    def hook(log):
        seen.append((len(log), (tmp_path / "a" / "log.npz").exists()))

    log = run_and_save(
        Simulator(exo, TASKS["transparent"](), duration=0.05), 0.05, tmp_path / "a", hook
    )
    assert seen == [(len(log), False)] and SimLog.load(tmp_path / "a").complete

    def broken(log):
        raise RuntimeError("hook failed")

    sim = Simulator(exo, TASKS["transparent"](), duration=0.05)
    with pytest.raises(RuntimeError, match="hook failed"):
        run_and_save(sim, 0.05, tmp_path / "b", broken)
    assert len(SimLog.load(tmp_path / "b")) == 50
