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
