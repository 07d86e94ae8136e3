"""Tests of the shared plotting helpers: the envelope keeps every extreme, workers match."""

import numpy as np

from exo_vsa import plotting


def test_envelope_keeps_every_peak_in_time_order():
    """A one-sample spike and dip survive the reduction; times stay increasing; the size is
    about the requested number of points; a short series comes back unchanged."""
    rng = np.random.default_rng(3)
    t = np.arange(10_001) * 1e-3
    y = np.sin(7.0 * t) + 0.01 * rng.standard_normal(t.size)
    y[5003], y[812] = 9.0, -4.0
    t_out, y_out = plotting.envelope(t, y, points=1000)
    assert y_out.max() == 9.0 and y_out.min() == -4.0
    assert 900 <= t_out.size <= 1100
    assert np.all(np.diff(t_out) > 0.0)
    assert np.array_equal(np.interp(t_out, t, y), y_out)  # every kept point is a sample
    short_t, short_y = plotting.envelope(t[:50], y[:50], points=1000)
    assert np.array_equal(short_t, t[:50]) and np.array_equal(short_y, y[:50])


def test_envelope_keeps_a_gap():
    """A NaN sample (a gap in the line) is kept, not bridged."""
    t = np.arange(5000, dtype=float)
    y = np.cos(t / 300.0)
    y[2501] = np.nan
    y[2600], y[2602] = -7.0, 7.0  # extremes beside a gap survive too
    y[2603] = np.nan
    _, y_out = plotting.envelope(t, y, points=500)
    assert np.isnan(y_out).sum() == 2
    assert np.nanmin(y_out) == -7.0 and np.nanmax(y_out) == 7.0


def test_workers_draw_the_same_files(tmp_path):
    """The forked workers write every job's file and return the paths in job order."""

    def job(name):
        def draw():
            plt = plotting.pyplot()
            fig, ax = plt.subplots()
            ax.plot([0, 1], [0, 1])
            return [plotting.save(fig, tmp_path / name)]

        return draw

    names = [f"f{k}.png" for k in range(3)]
    paths = plotting.draw_all([job(n) for n in names], workers=2)
    assert [p.name for p in paths] == names
    assert all((tmp_path / n).read_bytes()[:4] == b"\x89PNG" for n in names)


def test_a_workers_typed_error_is_raised_here_not_hung():
    """A job raising one of the library's errors (whose constructor takes more than a message,
    so it does not survive pickling) in a worker: the same typed error is raised in this
    process, and the other jobs' results are not lost to a hang."""
    import pytest

    from exo_vsa.exceptions import ParameterError

    def bad():
        raise ParameterError("fps", 0, "> 0")

    with pytest.raises(ParameterError, match="fps"):
        plotting.run_jobs([lambda: 1, bad, lambda: 3], workers=2)
    assert plotting.run_jobs([lambda: 1, lambda: 2, lambda: 3], workers=2) == [1, 2, 3]


def _three_jobs(first, second):
    """Module-level job maker for StandbyWorkers (it is pickled to the workers)."""
    return [lambda: first, lambda: second, lambda: first + second]


def _failing_jobs(fps):
    from exo_vsa.exceptions import ParameterError

    def bad():
        raise ParameterError("fps", fps, "> 0")

    return [lambda: 1, bad, lambda: 3]


def _dying_jobs():
    import os

    return [lambda: 1, lambda: os._exit(3)]


def _prepared():
    """What a worker prepared before its jobs arrived (module state inherited by its forks)."""
    return _PREPARED[0]


_PREPARED = ["not prepared"]


def _prepare():
    _PREPARED[0] = "prepared"


def _prepared_jobs():
    return [_prepared, _prepared, _prepared]


def test_standby_workers_return_results_in_job_order():
    """Workers forked before their inputs exist return every job's result in job order, see
    what ``prepare`` did (in the worker, not here), and the same holds with no worker forked."""
    with plotting.StandbyWorkers(2, _prepare) as workers:
        workers.start(_three_jobs, 2, 5)
        assert workers.results() == [2, 5, 7]
    assert _PREPARED[0] == "not prepared"  # prepared in the worker only
    with plotting.StandbyWorkers(2, _prepare) as workers:
        workers.start(_prepared_jobs)
        assert workers.results() == ["prepared"] * 3
    with plotting.StandbyWorkers(1) as workers:
        assert not workers.forked
        workers.start(_three_jobs, 1, 1)
        assert workers.results() == [1, 1, 2]


def test_standby_workers_raise_a_jobs_typed_error_and_a_dead_worker():
    """A job's own typed error is raised here (it does not pickle; the job is re-run here); a
    worker that dies raises BrokenProcessPool instead of hanging."""
    from concurrent.futures.process import BrokenProcessPool

    import pytest

    from exo_vsa.exceptions import ParameterError

    with plotting.StandbyWorkers(2) as workers:
        workers.start(_failing_jobs, 0)
        with pytest.raises(ParameterError, match="fps"):
            workers.results()
    with plotting.StandbyWorkers(2) as workers:
        workers.start(_dying_jobs)
        with pytest.raises(BrokenProcessPool):
            workers.results()


def test_standby_workers_given_no_jobs_are_stopped_and_reaped():
    """Leaving the block without jobs (the run failed, say) stops the forked worker, even in
    the middle of its preparation, and leaves no child process behind."""
    import os
    import time

    started = time.monotonic()
    with plotting.StandbyWorkers(2, lambda: time.sleep(30)) as workers:
        pid = workers._pid
        assert pid is not None
    assert time.monotonic() - started < 20.0  # not the 30 s preparation
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        pass  # gone and reaped
    else:
        raise AssertionError(f"worker {pid} still exists")


def _slow_job(folder):
    """Sleeps, then writes a file named after its process and returns its pid."""
    import os
    import time

    time.sleep(2.0)
    (folder / f"wrote-{os.getpid()}").write_text("late")
    return os.getpid()


def _slow_jobs(folder):
    import functools

    return [functools.partial(_slow_job, folder) for _ in range(3)]


def test_standby_workers_stopped_mid_job_all_stop(tmp_path):
    """Leaving the block while both workers are busy (a Ctrl-C, say) stops both at once (their
    own process group; the first reaps the second): no job writes anything afterwards, no
    worker outlives the block."""
    import os
    import time

    pids = []
    try:
        with plotting.StandbyWorkers(2) as workers:
            pids.append(workers._pid)
            workers.start(_slow_jobs, tmp_path)
            time.sleep(1.0)  # both workers inside a job
            raise KeyboardInterrupt
    except KeyboardInterrupt:
        pass
    time.sleep(2.5)  # past the jobs' own end
    assert not list(tmp_path.glob("wrote-*"))
    group = pids[0]
    try:
        os.killpg(group, 0)
    except ProcessLookupError:
        pass  # no process left in the workers' group
    else:
        raise AssertionError(f"a worker of group {group} still exists")


def test_prepared_frames_are_handed_out_once_per_signature():
    """subplots hands out a frame built ahead when its signature matches, each frame once, and
    builds a new figure otherwise."""
    plotting.prepare_frames([((2, 1), {"figsize": (4, 3)})])
    fig, axes = plotting.subplots(2, 1, figsize=(4, 3))
    again, _ = plotting.subplots(2, 1, figsize=(4, 3))
    other, _ = plotting.subplots(1, 1, figsize=(4, 3))
    assert len(axes) == 2 and again is not fig and len(other.axes) == 1
    for figure in (fig, again, other):
        plotting.pyplot().close(figure)
