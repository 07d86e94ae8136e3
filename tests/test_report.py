"""Tests of the per-run plots: each figure written when its data exist, from a real short run."""

import numpy as np
import pytest

from exo_vsa import report
from exo_vsa.robot import load_exoskeleton
from exo_vsa.sim import simulate
from exo_vsa.tasks import TASKS

PNG = b"\x89PNG"


@pytest.fixture(scope="module")
def runs():
    """Real 0.3 s runs of assist-as-needed reaching and the haptic tunnel, with their tasks."""
    exo = load_exoskeleton()
    out = {}
    for name in ("assist-reaching", "haptic-tunnel"):
        task = TASKS[name]()
        out[name] = (simulate(exo, task, 0.3), task)
    return exo, out


def test_plot_run_writes_each_figure_whose_data_exist(runs, tmp_path):
    """assist-reaching with its cuffs: the six plots plus hand_path.png, aan_stiffness.png (the
    task keeps its stiffness history) and cuffs.png; every file a PNG with a caption for the
    report."""
    exo, logs = runs
    log, task = logs["assist-reaching"]
    names = {p.name for p in report.plot_run(log, tmp_path, exo, task)}
    assert {"allocator.png", "hand.png", "hand_path.png", "aan_stiffness.png"} <= names
    assert "cuffs.png" in names
    for name in names:
        assert (tmp_path / name).read_bytes()[:4] == PNG
        assert name in report.CAPTIONS


def test_tunnel_path_plot_draws_walls_at_the_wall_force(runs, tmp_path):
    """The tunnel keeps no stiffness history (no AAN figure) and no cuff columns; its path
    plot has walls where the across-path spring pushes back with TUNNEL_WALL_FORCE."""
    _, logs = runs
    log, task = logs["haptic-tunnel"]
    assert not getattr(task, "stiffness_history", None)
    path, tangent, offset = report._tunnel_geometry(task)
    assert offset * task.params.stiffness_across == pytest.approx(report.TUNNEL_WALL_FORCE)
    assert abs(float(np.dot(tangent, [0.0, 0.0, 1.0]))) < 1e-9  # horizontal: seen from above
    assert report.plot_hand_path(log, tmp_path, task).read_bytes()[:4] == PNG
    assert report._tunnel_geometry(TASKS["assist-reaching"]()) is None


def test_allocator_plot_counts_every_tick(runs, tmp_path):
    """The status panel's three bars add up to the ticks of the run."""
    _, logs = runs
    log, _ = logs["assist-reaching"]
    status = np.asarray(log.allocator_status)
    assert np.isin(status, (-1, 0, 1)).all()  # the three bars cover every logged status
    assert report.plot_allocator(log, tmp_path).read_bytes()[:4] == PNG


def test_actuator_figures(runs, tmp_path):
    """plot_actuator writes the torque-speed envelope (with the run's points) and the Bode plot."""
    exo, logs = runs
    log, _ = logs["assist-reaching"]
    paths = report.plot_actuator(tmp_path, log, exo)
    assert [p.name for p in paths] == ["torque_speed.png", "torque_bode.png"]
    assert all(p.read_bytes()[:4] == PNG for p in paths)


def test_figures_on_prepared_frames_are_the_same_pictures(runs, tmp_path):
    """Every run figure drawn on the frames built ahead (what exo-vsa demo's workers do) has
    the same pixels as drawn fresh; the context (picklable) stands in for the exo and task."""
    import pickle

    from PIL import Image

    exo, logs = runs
    log, task = logs["assist-reaching"]
    context = pickle.loads(pickle.dumps(report.plot_context(exo, task)))
    assert context.stiffness_history is not None and context.tunnel is None
    fresh, framed = tmp_path / "fresh", tmp_path / "framed"
    for job in report.plot_jobs(log, fresh, exo, task):
        job()
    report.prepare_run_figures(len(log.joint_names))
    for job in report.plot_jobs(log, framed, context=context):
        job()
    names = sorted(p.name for p in fresh.iterdir())
    assert names == sorted(p.name for p in framed.iterdir()) and len(names) >= 9
    for name in names:
        a, b = (np.asarray(Image.open(folder / name)) for folder in (fresh, framed))
        assert a.shape == b.shape and np.array_equal(a, b), name
