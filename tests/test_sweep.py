"""Sweeps: the design, a sweep on a Dask LocalCluster resumed, a row rerun alone from its
record, the local process pool through the command line."""

import json
import shutil
from pathlib import Path

import pytest

from exo_vsa.cli import main
from exo_vsa.exceptions import MissingExtraError, StudyError
from exo_vsa.study import load_study, parse_study
from exo_vsa.sweep import (
    design_of,
    read_record,
    require,
    rerun,
    row_directory,
    run_sweep,
    sweep_rows,
)

pytest.importorskip("pandas", reason="the sweep extra (pip install 'exo_vsa[sweep]')")

EXAMPLE = Path(__file__).resolve().parents[1] / "demos" / "study_example.toml"
RANDOM = Path(__file__).resolve().parents[1] / "demos" / "study_sweep.toml"

SHORT = """
[study]
name = "short-sweep"
duration = 0.2

[task]
name = "passive-rom"

[task.params]
move_time = 0.1
hold_time = 0.05

[patient]
height = 1.7
mass = 70

[simulator]
allocator_rate = 50

[outputs]
plots = false

[sweep]
"task.params.move_time" = [0.1, 0.15]
"""


def physics(metrics):
    """A record's metrics without the wall-clock ones."""
    from exo_vsa.sim.metrics import TIMING_METRICS

    return {k: v for k, v in metrics.items() if k not in TIMING_METRICS}


def test_grid_is_every_combination_times_every_patient():
    """A grid of 2 x 3 values over 2 patients is 12 rows, the last axis fastest, seeded."""
    document = {
        "task": {"name": "assist-reaching"},
        "patient": [{"name": "a"}, {"name": "b"}],
        "sweep": {"task.impairment": [0.2, 0.5], "task.aan.gain": [1e4, 2e4, 3e4]},
    }
    rows = sweep_rows(parse_study(document))
    assert len(rows) == 12 and [r.patient for r in rows[:2]] == ["a", "b"]
    assert rows[2].parameters == {"task.impairment": 0.2, "task.aan.gain": 2e4}
    assert len({r.seed for r in rows}) == 12 and len({r.key for r in rows}) == 12
    assert rows[5].study().task_options["aan"].gain == 3e4  # the override reached the task
    assert rows[5].study().patients[0].name == "b" and "sweep" not in rows[5].document


def test_random_design_is_seeded_and_inside_its_ranges():
    """The shipped random design draws the same cells for its seed, inside [low, high], and
    other seeds draw others; the shipped grid example has at least 4 runs."""
    study = load_study(RANDOM)
    design = design_of(study)
    assert design.mode == "random" and design.cells() == design.cells()
    for cell in design.cells():
        for key, (low, high) in study.sweep.items():
            assert low <= cell[key] <= high
    other = design_of(
        parse_study({**study.document, "sweep": {**study.document["sweep"], "seed": 9}})
    )
    assert other.cells() != design.cells()
    assert len(sweep_rows(load_study(EXAMPLE))) >= 4


def test_design_options_are_validated():
    """A random design without samples, or a bad mode, is refused naming the key."""
    base = {"task": {"name": "assist-reaching"}}
    with pytest.raises(StudyError, match="sweep.mode"):
        parse_study({**base, "sweep": {"mode": "latin", "task.impairment": [0.2]}})
    with pytest.raises(StudyError, match="sweep.samples"):
        design_of(parse_study({**base, "sweep": {"mode": "random", "task.impairment": [0.2, 0.4]}}))


def test_missing_extra_names_the_sweep_extra():
    """A package the sweep needs and cannot import raises MissingExtraError naming 'sweep'."""
    with pytest.raises(MissingExtraError, match=r"exo_vsa\[sweep\]"):
        require("no_such_package_exo_vsa", "a test")


@pytest.fixture(scope="module")
def dask_sweep(tmp_path_factory):
    """The short sweep run on a one-worker Dask LocalCluster (threads, in this process)."""
    distributed = pytest.importorskip("distributed")
    from exo_vsa.sweep import dask_executor

    folder = tmp_path_factory.mktemp("sweep")
    path = folder / "study.toml"
    path.write_text(SHORT)
    out = folder / "out"
    cluster = distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None
    )
    client, executor = dask_executor(cluster)
    try:
        first = run_sweep(path, out, executor=executor, progress=False)
        shutil.rmtree(row_directory(out, 1))  # as if the sweep had stopped after row 0
        resumed = run_sweep(path, out, executor=executor, progress=False)
    finally:
        client.close()
        cluster.close()
    return path, out, first, resumed


def test_sweep_on_a_dask_cluster_writes_the_table_and_resumes(dask_sweep):
    """Every row ran on the cluster; results.parquet/csv hold one row per run with the swept
    key and metrics; the rerun ran only the missing row and reproduced it."""
    pd = pytest.importorskip("pandas")
    path, out, first, resumed = dask_sweep
    assert (first.ran, first.skipped, first.not_ok) == (2, 0, 0)
    assert (resumed.ran, resumed.skipped) == (1, 1)
    table = pd.read_parquet(out / "results.parquet")
    assert list(table["task.params.move_time"]) == [0.1, 0.15]
    assert {"row", "patient", "seed", "status", "tracking_rms_joint_rad"} <= set(table.columns)
    assert (table["status"] == "ok").all() and table["duration_s"].tolist() == pytest.approx(
        [0.2, 0.2]
    )
    assert pd.read_csv(out / "results.csv").shape == table.shape
    assert physics(resumed.records[1]["metrics"]) == physics(first.records[1]["metrics"])
    record = read_record(out, 0)
    assert record["study_sha256"] and record["versions"]["exo_vsa"] and record["seed"]
    assert read_record(out, 1)["model_cached"] is True  # the worker kept the model of row 0
    summary = json.loads((out / "sweep.json").read_text())
    assert summary["rows"] == 2 and summary["ran"] == 1


def test_a_row_reruns_alone_from_its_record(dask_sweep, capsys):
    """rerun(DIR, row) reproduces the recorded metrics from the record alone (the study file
    gone), and the row's study.toml runs with exo-vsa run; --only reruns one row."""
    path, out, first, _ = dask_sweep
    moved = path.with_suffix(".moved")
    path.rename(moved)
    try:
        again = rerun(out, 1)
    finally:
        moved.rename(path)
    assert again["parameters"] == {"task.params.move_time": 0.15}
    assert physics(again["metrics"]) == physics(read_record(out, 1)["metrics"])
    assert main(["sweep", str(path), "--out", str(out), "--only", "0"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert physics(printed["metrics"]) == physics(first.records[0]["metrics"])


def test_cli_sweeps_on_local_processes_with_plots(tmp_path, capsys):
    """exo-vsa sweep --workers 1: a process pool, the table on stdout, results and a plot."""
    path = tmp_path / "study.toml"
    path.write_text(SHORT)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1", "--no-progress"]) == 0
    captured = capsys.readouterr()
    assert "task.params.move_time" in captured.out and "2 runs" in captured.err
    assert (out / "results.parquet").is_file() and (out / "results.csv").is_file()
    assert list(out.glob("*_vs_task.params.move_time.png"))
    assert main(["run", str(path)]) == 2  # exo-vsa run points at exo-vsa sweep
    assert "exo-vsa sweep" in capsys.readouterr().err
