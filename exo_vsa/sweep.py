"""Sweeps: a study file's ``[sweep]`` design run on a :class:`concurrent.futures.Executor`.

A sweep is a study (:mod:`exo_vsa.study`) with a ``[sweep]`` table of dotted keys and value
lists and the design's options::

    [sweep]
    mode = "grid"                          # "grid" (default) or "random"
    samples = 8                            # random: how many cells
    seed = 0                               # random: the design's seed; every run's seed
    "task.aan.gain" = [10000.0, 30000.0]   # any key with_overrides accepts
    "patient.0.mass" = [60.0, 90.0]

A grid is every combination of the axes (in the table's order, the last axis fastest). A random
design draws ``samples`` cells with ``numpy.random.default_rng(seed)``: an axis of two numbers
``[low, high]`` is a range (uniform; integers when both are integers), any other axis a set of
choices. Every cell runs once per patient of the study: one *row* per (cell, patient), numbered
in that order.

Where the runs go: local processes by default (:class:`~concurrent.futures.ProcessPoolExecutor`
on the ``spawn`` start method, ``workers`` of them), or any executor, e.g. a Dask cluster's
(:func:`dask_executor`, the ``sweep`` extra). A worker loads a patient's model once and keeps it
(:func:`cached_model`, per thread, keyed by the URDF, the hand frame and the body size): imports
and model loading outweigh a short run.

What is written under the output folder ``DIR``:

- ``DIR/runs/NNNN/record.json`` for every finished row, written by the parent as results come
  in: the row, its cell, patient and parameters, its seed, status (``ok``, ``diverged``: the
  simulator stopped on a :class:`~exo_vsa.exceptions.SimulationError`, its partial metrics kept;
  ``failed``: the study refused the cell), the metrics, simulated and wall time, the study
  file and its SHA-256, the package versions; and ``DIR/runs/NNNN/study.toml``, the row's own
  study (overrides applied, one patient, no sweep): ``exo-vsa run`` runs it alone, and so do
  :func:`rerun` and ``exo-vsa sweep STUDY --only ROW``.
- ``DIR/results.parquet`` and ``DIR/results.csv``: one row per run, the parameters (named by
  their dotted key) and the metrics (SI; per-joint lists as ``<metric>_<joint>``).
- ``DIR/sweep.json``: the design, the study's hash, versions, wall time and throughput;
  ``DIR/<metric>_vs_<key>.png``: the metric against each swept parameter.

Resuming: a rerun of the same sweep into the same folder skips every row whose record is there
with the same key (the SHA-256 of the row's study and seed) and status ``ok`` or ``diverged``;
``failed`` rows and rows whose study changed run again.

Seeds: the simulator is deterministic today (no noise models); each row's seed
(:func:`row_seed`, from the design's seed and the row number) seeds ``random`` and
``numpy.random`` in the worker before the run and is recorded, so a stochastic model added later
reruns alike.

The table functions need pandas and pyarrow and Dask needs ``distributed``: the ``sweep`` extra
(``pip install 'exo_vsa[sweep]'``); without it :class:`~exo_vsa.exceptions.MissingExtraError`
says so.
"""

from __future__ import annotations

import concurrent.futures
import copy
import dataclasses
import hashlib
import importlib
import itertools
import json
import math
import multiprocessing
import os
import platform
import random
import socket
import sys
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from exo_vsa.exceptions import ExoVsaError, MissingExtraError, SimulationError, StudyError
from exo_vsa.study import (
    SWEEP_OPTIONS,
    PatientSpec,
    Study,
    build_simulator,
    dump_toml,
    load_model,
    load_study,
    parse_study,
    with_overrides,
)
from exo_vsa.units import jsonable

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

#: Packages whose versions every record carries.
VERSIONED = ("exo_vsa", "numpy", "scipy", "pin", "osqp", "numba")
#: Statuses of a finished row that a resumed sweep keeps.
FINISHED = ("ok", "diverged")
#: Metrics plotted by default, the first one the runs report.
DEFAULT_METRICS = ("tracking_rms_hand_m", "tracking_rms_joint_rad", "interaction_torque_rms_Nm")
#: Metric keys that are not table columns (constant or textual).
SKIPPED_METRICS = ("task",)


def require(package: str, purpose: str) -> Any:
    """Import ``package`` from the ``sweep`` extra, or raise :class:`MissingExtraError`."""
    try:
        return importlib.import_module(package)
    except ImportError as error:
        raise MissingExtraError(package, "sweep", purpose) from error


# --- the design ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Design:
    """A sweep's design (from the study's ``[sweep]`` table).

    Attributes:
        mode: ``"grid"`` or ``"random"``.
        axes: Dotted key -> the values (grid) or a range/choices (random).
        samples: Cells of a random design.
        seed: The design's seed (random sampling and every row's seed).
    """

    mode: str
    axes: Mapping[str, tuple[Any, ...]]
    samples: int
    seed: int

    def cells(self) -> list[dict[str, Any]]:
        """The cells: dotted key -> value, in row order (module docstring)."""
        keys = list(self.axes)
        if self.mode == "grid":
            return [
                dict(zip(keys, values, strict=True))
                for values in itertools.product(*self.axes.values())
            ]
        rng = np.random.default_rng(self.seed)
        return [{key: _draw(rng, self.axes[key]) for key in keys} for _ in range(self.samples)]


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _draw(rng: np.random.Generator, values: tuple[Any, ...]) -> Any:
    """One value of a random design's axis: a ``[low, high]`` range or one of the choices."""
    if len(values) == 2 and all(_is_number(v) for v in values):
        low, high = values
        if isinstance(low, int) and isinstance(high, int):
            return int(rng.integers(min(low, high), max(low, high) + 1))
        return float(rng.uniform(low, high))
    return copy.deepcopy(values[int(rng.integers(len(values)))])


def design_of(study: Study) -> Design:
    """The design of ``study``'s ``[sweep]`` table (validated by :func:`load_study`).

    Raises:
        StudyError: The study has no sweep axis, or a random design without ``samples``.
    """
    table = dict(study.document.get("sweep", {}))
    if not study.sweep:
        raise StudyError(study.source, "sweep", table, "a [sweep] table with at least one axis")
    mode = table.get("mode", "grid")
    if mode == "random" and "samples" not in table:
        raise StudyError(study.source, "sweep.samples", None, SWEEP_OPTIONS["samples"])
    return Design(mode, dict(study.sweep), int(table.get("samples", 1)), int(table.get("seed", 0)))


def row_seed(design_seed: int, row: int) -> int:
    """The seed of row ``row`` (a 32-bit integer from ``numpy.random.SeedSequence``)."""
    return int(np.random.SeedSequence(design_seed, spawn_key=(row,)).generate_state(1)[0])


@dataclass(frozen=True)
class SweepRow:
    """One run of a sweep: what a worker needs (it pickles), and how it is recorded.

    Attributes:
        row: Row number (cells times patients, in order).
        cell: The cell's number in the design.
        patient: The patient's name.
        parameters: The cell: dotted key -> value.
        seed: The row's seed (:func:`row_seed`).
        document: The row's own study (overrides applied, one patient, no ``[sweep]``).
        source: The sweep's study file (for messages).
        base: Folder its relative paths are resolved against.
        study_sha256: SHA-256 of the sweep's study file (of its TOML text when in memory).
    """

    row: int
    cell: int
    patient: str
    parameters: Mapping[str, Any]
    seed: int
    document: Mapping[str, Any] = field(repr=False)
    source: str
    base: str
    study_sha256: str

    @property
    def study_toml(self) -> str:
        """The row's study as TOML (``exo-vsa run`` runs it alone)."""
        return dump_toml(self.document)

    @property
    def key(self) -> str:
        """SHA-256 of the row's study and seed: a resumed sweep skips a record with this key."""
        text = f"{self.study_toml}\nseed = {self.seed}\n"
        return hashlib.sha256(text.encode()).hexdigest()

    def study(self) -> Study:
        """The row's study, validated."""
        return parse_study(self.document, self.source, Path(self.base))


def study_hash(study: Study) -> str:
    """SHA-256 of the study's file (of its TOML text for a study without one)."""
    path = Path(study.source)
    data = path.read_bytes() if path.is_file() else study.to_toml().encode()
    return hashlib.sha256(data).hexdigest()


def sweep_rows(study: Study) -> list[SweepRow]:
    """Every row of ``study``'s sweep, each cell validated (:func:`with_overrides`).

    Raises:
        StudyError: No sweep, or a cell the study refuses (naming the key).
    """
    design = design_of(study)
    base = str(Path(study.source).parent.resolve()) if Path(study.source).is_file() else "."
    digest = study_hash(study)
    rows: list[SweepRow] = []
    for cell, parameters in enumerate(design.cells()):
        changed = with_overrides(study, parameters, base=Path(base), keep_sweep=False)
        patients = changed.document["patient"]
        for index, spec in enumerate(changed.patients):
            document = copy.deepcopy(dict(changed.document))
            document["patient"] = [dict(patients[index], name=spec.name)]
            row = len(rows)
            rows.append(
                SweepRow(
                    row=row,
                    cell=cell,
                    patient=spec.name,
                    parameters=jsonable(parameters),
                    seed=row_seed(design.seed, row),
                    document=document,
                    source=study.source,
                    base=base,
                    study_sha256=digest,
                )
            )
    return rows


# --- one run (in a worker) ----------------------------------------------------------------

_MODELS = threading.local()


def cached_model(study: Study, spec: PatientSpec) -> tuple[Any, bool]:
    """``(ExoModel, was it cached)`` for ``spec``'s run: loaded once per worker thread, keyed by
    the URDF, the hand frame and the body size (a model's Pinocchio workspaces are not shared
    between threads)."""
    models: dict[Any, Any] = getattr(_MODELS, "models", None) or {}
    _MODELS.models = models
    key = (str(study.urdf), study.hand_frame, spec.anthropometry)
    if key in models:
        return models[key], True
    models[key] = model = load_model(study, spec)
    return model, False


def versions() -> dict[str, str]:
    """The versions of Python and the packages a run depends on (:data:`VERSIONED`)."""
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for name in VERSIONED:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "unknown"
    return out


def run_row(row: SweepRow, keep_log: bool = False) -> dict[str, Any]:
    """Run one row (in a worker) and return its record (module docstring; JSON-ready).

    Args:
        row: The row.
        keep_log: Put the :class:`~exo_vsa.sim.SimLog` on the record as ``"log"`` (not JSON;
            the parent saves it and drops it).

    Raises:
        Whatever is not an :class:`~exo_vsa.exceptions.ExoVsaError` (a bug, not a result).
    """
    started = time.perf_counter()
    random.seed(row.seed)
    np.random.seed(row.seed)  # noqa: NPY002 - the global generator a model might draw from
    record: dict[str, Any] = {
        "row": row.row,
        "cell": row.cell,
        "patient": row.patient,
        "parameters": dict(row.parameters),
        "seed": row.seed,
        "key": row.key,
        "status": "ok",
        "error": None,
        "metrics": {},
        "joint_names": [],
        "duration_s": 0.0,
        "run_wall_time_s": None,
        "model_cached": None,
        "study_file": row.source,
        "study_base": row.base,
        "study_sha256": row.study_sha256,
        "versions": versions(),
        "worker": f"{socket.gethostname()}:{os.getpid()}:{threading.get_ident()}",
    }
    log = None
    try:
        study = row.study()
        spec = study.patients[0]
        exo, record["model_cached"] = cached_model(study, spec)
        sim = build_simulator(study, spec, exo)
        record["joint_names"] = list(exo.joint_names)
        try:
            log = sim.run(sim.duration)
        except SimulationError as error:
            record.update(status="diverged", error=str(error))
            log = getattr(error, "log", None)
        if log is not None:
            record["metrics"] = jsonable(log.metrics)
            record["duration_s"] = float(log.metrics["duration_s"])
            record["run_wall_time_s"] = (
                log.metrics["duration_s"] / log.metrics["real_time_factor"]
                if log.metrics.get("real_time_factor")
                else None
            )
    except ExoVsaError as error:
        record.update(status="failed", error=f"{type(error).__name__}: {error}")
    record["wall_time_s"] = time.perf_counter() - started
    if keep_log:
        record["log"] = log
    return record


# --- records on disk ----------------------------------------------------------------------


def row_directory(directory: str | Path, row: int) -> Path:
    """``DIR/runs/NNNN``: where row ``row``'s record and study are."""
    return Path(directory) / "runs" / f"{row:04d}"


def _write_atomic(path: Path, text: str) -> None:
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_text(text, encoding="utf-8")
    os.replace(temporary, path)


def write_record(directory: str | Path, row: SweepRow, record: Mapping[str, Any]) -> Path:
    """Write the row's study and then its record (atomically: a record is never half there);
    returns the record's path. A ``"log"`` on the record is saved beside them as ``log.npz``."""
    folder = row_directory(directory, row.row)
    folder.mkdir(parents=True, exist_ok=True)
    _write_atomic(folder / "study.toml", row.study_toml)
    log = record.get("log")
    if log is not None:
        log.save(folder)
    data = {k: v for k, v in record.items() if k != "log"}
    _write_atomic(folder / "record.json", json.dumps(jsonable(data), indent=1, allow_nan=False))
    return folder / "record.json"


def read_record(directory: str | Path, row: int) -> dict[str, Any] | None:
    """Row ``row``'s record under ``directory``, or None when there is none (or it is broken)."""
    path = row_directory(directory, row) / "record.json"
    try:
        record: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return record


def is_done(directory: str | Path, row: SweepRow) -> bool:
    """True when ``row`` has a finished record with its key (a resumed sweep skips it)."""
    record = read_record(directory, row.row)
    return record is not None and record.get("key") == row.key and record["status"] in FINISHED


def row_from_record(directory: str | Path, row: int) -> SweepRow:
    """The :class:`SweepRow` recorded under ``directory`` (its study and seed).

    Raises:
        StudyError: No record for ``row`` there.
    """
    record = read_record(directory, row)
    folder = row_directory(directory, row)
    if record is None or not (folder / "study.toml").is_file():
        raise StudyError(str(folder), "row", row, f"a recorded row (record.json in {folder})")
    document = tomllib.loads((folder / "study.toml").read_text(encoding="utf-8"))
    return SweepRow(
        row=row,
        cell=record["cell"],
        patient=record["patient"],
        parameters=record["parameters"],
        seed=record["seed"],
        document=document,
        source=record["study_file"],
        base=record["study_base"],
        study_sha256=record["study_sha256"],
    )


def rerun(directory: str | Path, row: int) -> dict[str, Any]:
    """Run row ``row`` of the sweep recorded in ``directory`` again, alone, from its record
    (its study and seed; the sweep's file is not needed); returns the new record (not written).

    Raises:
        StudyError: No record for ``row``.
    """
    return run_row(row_from_record(directory, row))


# --- the sweep ----------------------------------------------------------------------------


@dataclass(frozen=True)
class SweepResult:
    """A finished sweep.

    Attributes:
        directory: The output folder.
        records: Every row's record, in row order.
        table: The results as a ``pandas.DataFrame`` (one row per run).
        ran: Rows run now. skipped: Rows found finished (resumed).
        simulated_s: Simulated time of the rows run now [s].
        wall_time_s: Wall time of this call [s], the executor's start included.
        files: Files written (results, plots, ``sweep.json``).
    """

    directory: Path
    records: tuple[dict[str, Any], ...]
    table: Any
    ran: int
    skipped: int
    simulated_s: float
    wall_time_s: float
    files: tuple[Path, ...] = ()

    @property
    def throughput(self) -> float | None:
        """Simulated seconds per wall second of this call (None when nothing ran)."""
        if not self.ran or self.wall_time_s <= 0.0:
            return None
        return self.simulated_s / self.wall_time_s

    @property
    def not_ok(self) -> int:
        """Rows not ``ok`` (diverged or failed)."""
        return sum(r["status"] != "ok" for r in self.records)


def local_executor(workers: int | None = None) -> concurrent.futures.Executor:
    """``workers`` local processes (default: one per core) on the ``spawn`` start method
    (a clean interpreter per worker: no inherited threads or locks)."""
    count = workers or os.cpu_count() or 1
    if count < 1:
        raise StudyError("<command line>", "workers", workers, "an integer >= 1")
    context = multiprocessing.get_context("spawn")
    return concurrent.futures.ProcessPoolExecutor(max_workers=count, mp_context=context)


def dask_executor(address: str | Any) -> tuple[Any, concurrent.futures.Executor]:
    """``(client, executor)`` of a Dask ``distributed`` scheduler (an address such as
    ``"tcp://10.0.0.2:8786"``, or a ``LocalCluster``); close the client when done.

    Raises:
        MissingExtraError: dask.distributed is not installed (the ``sweep`` extra).
    """
    distributed = require("distributed", "exo-vsa sweep --scheduler (Dask)")
    client = distributed.Client(address)
    return client, client.get_executor()


def _progress(total: int, initial: int, show: bool | None, name: str) -> Any:
    from tqdm import tqdm

    if show is None:
        show = sys.stderr.isatty()
    return tqdm(
        total=total, initial=initial, disable=not show, desc=f"sweep {name}", unit="run",
        file=sys.stderr,
    )  # fmt: skip


def run_sweep(
    study: Study | str | Path,
    out: str | Path | None = None,
    *,
    executor: concurrent.futures.Executor | None = None,
    workers: int | None = None,
    progress: bool | None = None,
    save_logs: bool = False,
    metric: str | None = None,
    on_record: Callable[[dict[str, Any]], object] | None = None,
) -> SweepResult:
    """Run ``study``'s sweep (module docstring), resuming what ``out`` already holds.

    Args:
        study: A study with a ``[sweep]`` table, or its file.
        out: Output folder; default the study's ``[outputs] dir``.
        executor: Where the runs go (any :class:`concurrent.futures.Executor`, e.g. from
            :func:`dask_executor`; left running). Default: :func:`local_executor`.
        workers: Local processes when no ``executor`` is given (default: one per core, at most
            one per row to run).
        progress: Progress bar on stderr (None: when stderr is a terminal).
        save_logs: Also save each run's ``log.npz`` beside its record.
        metric: The metric plotted against the swept parameters (default: the first of
            :data:`DEFAULT_METRICS` the runs report).
        on_record: Called with each new record as it arrives (in the parent).

    Raises:
        StudyError: No sweep, or a refused cell (before any run).
        MissingExtraError: pandas or pyarrow missing (before any run).
    """
    started = time.perf_counter()
    if not isinstance(study, Study):
        study = load_study(study)
    require("pandas", "exo-vsa sweep's results table")
    require("pyarrow", "exo-vsa sweep's results.parquet")
    directory = Path(out) if out is not None else study.outputs.directory
    rows = sweep_rows(study)
    directory.mkdir(parents=True, exist_ok=True)
    todo = [row for row in rows if not is_done(directory, row)]
    simulated = 0.0
    bar = _progress(len(rows), len(rows) - len(todo), progress, study.name)
    pool, own = executor, False
    if todo and pool is None:
        pool, own = local_executor(min(workers or os.cpu_count() or 1, len(todo))), True
    try:
        if todo and pool is not None:
            for record in _results(pool, todo, save_logs):
                write_record(directory, rows[record["row"]], record)
                simulated += record["duration_s"]
                bar.update(1)
                if on_record is not None:
                    on_record(record)
    finally:
        bar.close()
        if own and pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    records = []
    for row in rows:
        found = read_record(directory, row.row)
        if found is None:  # pragma: no cover - written above
            raise StudyError(study.source, "row", row.row, "a record after the run")
        records.append(found)
    table = results_table(records, list(study.sweep))
    files = write_results(directory, study, table, metric)
    wall = time.perf_counter() - started
    done = len(rows) - len(todo)
    result = SweepResult(directory, tuple(records), table, len(todo), done, simulated, wall)
    _write_atomic(directory / "sweep.json", json.dumps(_summary(study, result), indent=1))
    return dataclasses.replace(result, files=(*files, directory / "sweep.json"))


def _results(
    pool: concurrent.futures.Executor, rows: Sequence[SweepRow], save_logs: bool
) -> Iterator[dict[str, Any]]:
    """Each row's record as it finishes (pending runs are cancelled if the caller stops)."""
    futures = [pool.submit(run_row, row, save_logs) for row in rows]
    try:
        for future in concurrent.futures.as_completed(futures):
            yield future.result()
    finally:
        for future in futures:
            future.cancel()


def run_only(study: Study | str | Path, row: int, out: str | Path | None = None) -> dict[str, Any]:
    """Run row ``row`` of ``study``'s sweep alone, in this process; write its record under
    ``out`` (when given) and return it.

    Raises:
        StudyError: No such row (the message gives the count).
    """
    if not isinstance(study, Study):
        study = load_study(study)
    rows = sweep_rows(study)
    if not 0 <= row < len(rows):
        raise StudyError(study.source, "row", row, f"a row number in [0, {len(rows) - 1}]")
    record = run_row(rows[row])
    if out is not None:
        write_record(out, rows[row], record)
    return record


def _summary(study: Study, result: SweepResult) -> dict[str, Any]:
    design = design_of(study)
    return jsonable(
        {
            "study": study.name,
            "study_file": study.source,
            "study_sha256": study_hash(study),
            "mode": design.mode,
            "axes": {k: list(v) for k, v in design.axes.items()},
            "samples": design.samples if design.mode == "random" else None,
            "seed": design.seed,
            "rows": len(result.records),
            "ran": result.ran,
            "skipped": result.skipped,
            "not_ok": result.not_ok,
            "wall_time_s": result.wall_time_s,
            "simulated_s": result.simulated_s,
            "throughput_sim_s_per_wall_s": result.throughput,
            "versions": versions(),
        }
    )


# --- results ------------------------------------------------------------------------------


def _cell(value: Any) -> Any:
    """A table cell: numbers, strings, bools and None as they are, anything else as JSON."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return json.dumps(value)


def flat_metrics(metrics: Mapping[str, Any], joint_names: Sequence[str]) -> dict[str, Any]:
    """A record's metrics as table columns: per-joint lists as ``<metric>_<joint>``."""
    out: dict[str, Any] = {}
    for key, value in metrics.items():
        if key in SKIPPED_METRICS:
            continue
        if isinstance(value, list):
            names = list(joint_names) if len(value) == len(joint_names) else range(len(value))
            for name, item in zip(names, value, strict=True):
                out[f"{key}_{name}"] = _cell(item)
        else:
            out[key] = _cell(value)
    return out


def results_table(records: Sequence[Mapping[str, Any]], keys: Sequence[str]) -> Any:
    """One row per run: ``row, cell, patient``, the swept parameters (by dotted key),
    ``seed, status, error, duration_s, wall_time_s`` and the metrics (``pandas.DataFrame``)."""
    pd = require("pandas", "exo-vsa sweep's results table")
    lines = []
    for record in records:
        line: dict[str, Any] = {
            "row": record["row"],
            "cell": record["cell"],
            "patient": record["patient"],
        }
        line.update({key: _cell(record["parameters"].get(key)) for key in keys})
        line.update(
            seed=record["seed"],
            status=record["status"],
            error=record["error"],
            duration_s=record["duration_s"],
            wall_time_s=record["wall_time_s"],
        )
        metrics = flat_metrics(record["metrics"], record.get("joint_names", []))
        metrics.pop("error", None)  # the record's own column
        line.update({k: v for k, v in metrics.items() if k not in line})
        lines.append(line)
    frame = pd.DataFrame(lines)
    for column in frame.columns:  # a column of None and numbers is numeric (NaN)
        if frame[column].dtype == object and frame[column].map(_numeric_or_none).all():
            frame[column] = pd.to_numeric(frame[column])
    return frame


def _numeric_or_none(value: Any) -> bool:
    return value is None or (_is_number(value))


def pick_metric(table: Any, metric: str | None = None) -> str | None:
    """``metric``, or the first of :data:`DEFAULT_METRICS` with a value in ``table``.

    Raises:
        StudyError: ``metric`` is not a numeric column (the message lists them).
    """
    numeric = [c for c in table.columns if str(table[c].dtype).startswith(("float", "int"))]
    if metric is not None:
        if metric not in numeric:
            raise StudyError("<sweep>", "metric", metric, f"a numeric column among {numeric}")
        return metric
    for name in DEFAULT_METRICS:
        if name in numeric and table[name].notna().any():
            return name
    return None


def _edge_units(metric: str) -> tuple[float, str]:
    """Scale and unit label of ``metric`` on a plot (clinical units at the edge)."""
    if metric.endswith("_m"):
        return 1e3, "mm"
    if metric.endswith("_rad"):
        return 180.0 / math.pi, "deg"
    if metric.endswith("_Nm"):
        return 1.0, "N·m"
    return 1.0, ""


def plot_sweep(table: Any, keys: Sequence[str], metric: str, directory: Path) -> list[Path]:
    """``<metric>_vs_<key>.png`` for every swept key: the metric of every run against the
    parameter, one series per patient, the mean over the other axes as a line."""
    from exo_vsa import plotting

    plt = plotting.pyplot()
    scale, unit = _edge_units(metric)
    files = []
    for key in keys:
        values = table[key]
        numeric = values.map(_is_number).all()
        labels = sorted(values.unique(), key=str) if not numeric else None
        fig, ax = plt.subplots(figsize=(5.0, 3.4))
        for patient, part in table.groupby("patient", sort=False):
            x = part[key] if numeric else part[key].map(labels.index)  # type: ignore[union-attr]
            y = part[metric] * scale
            ax.plot(x, y, "o", alpha=0.7, label=str(patient))
            mean = y.groupby(x).mean()
            ax.plot(mean.index, mean.values, "-", alpha=0.6, color=ax.lines[-1].get_color())
        if labels is not None:
            ax.set_xticks(range(len(labels)), [str(v) for v in labels])
        ax.set_xlabel(key)
        ax.set_ylabel(f"{metric} ({unit})" if unit else metric)
        ax.grid(alpha=0.3)
        if table["patient"].nunique() > 1:
            ax.legend(fontsize=8)
        files.append(plotting.save(fig, directory / f"{metric}_vs_{key}.png"))
    return files


def write_results(
    directory: Path, study: Study, table: Any, metric: str | None = None
) -> list[Path]:
    """``results.parquet``, ``results.csv`` and the plots of ``metric`` (module docstring)."""
    parquet, csv = directory / "results.parquet", directory / "results.csv"
    table.to_parquet(parquet, index=False)
    table.to_csv(csv, index=False, float_format="%.9g")
    files = [parquet, csv]
    chosen = pick_metric(table, metric)
    if chosen is not None:
        files += plot_sweep(table, list(study.sweep), chosen, directory)
    return files


__all__ = [
    "DEFAULT_METRICS",
    "FINISHED",
    "Design",
    "SweepResult",
    "SweepRow",
    "cached_model",
    "dask_executor",
    "design_of",
    "local_executor",
    "plot_sweep",
    "read_record",
    "rerun",
    "results_table",
    "row_directory",
    "row_from_record",
    "row_seed",
    "run_only",
    "run_row",
    "run_sweep",
    "sweep_rows",
    "write_record",
    "write_results",
]
