"""Sweep scaling: a plain loop (the model reloaded every run) against exo_vsa.sweep on 1 and 2
local processes and on a Dask LocalCluster of 1 and 2 worker processes.

Run: ``.venv/bin/python bench/sweep.py [GAINS [DURATION]]``. The sweep is
``demos/study_example.toml`` with GAINS adaptation gains (default 4) for its two patients:
2 * GAINS runs of DURATION seconds (default 10, the task's own; the example's 2 s runs are
dominated by starting the workers). Prints the
wall time of each way (pool or cluster start, worker imports and model loads included; a Dask
cluster's own start shown apart), the throughput in simulated seconds per wall second and its
ratio to one local worker. Measured on a shared machine: other load shows in the figures;
nothing here is asserted.
"""

from __future__ import annotations

import os
import resource
import sys
import tempfile
import time
from pathlib import Path

from exo_vsa.study import load_study, parse_study, run_study
from exo_vsa.sweep import dask_executor, run_sweep, sweep_rows

EXAMPLE = Path(__file__).resolve().parent.parent / "demos" / "study_example.toml"


def study_with(gains: int, duration: float):
    """The example sweep with ``gains`` adaptation gains from 1e4 to 4e4 [N/m per m] and runs
    of ``duration`` [s]."""
    document = dict(load_study(EXAMPLE).document)
    document["study"] = {**document["study"], "duration": duration}
    values = [1e4 + 3e4 * i / max(gains - 1, 1) for i in range(gains)]
    document["sweep"] = {"task.aan.gain": values}
    document["outputs"] = {"plots": False}
    return parse_study(document, str(EXAMPLE), EXAMPLE.parent)


def plain_loop(study, out: Path) -> tuple[float, float]:
    """Every row through run_study in this process (a model load per run): (wall, sim) [s]."""
    started = time.perf_counter()
    simulated = 0.0
    for row in sweep_rows(study):
        for run in run_study(row.study(), out / f"{row.row:04d}"):
            simulated += run.log.metrics["duration_s"]
    return time.perf_counter() - started, simulated


def cpu_seconds() -> float:
    """User + system CPU time of this process and its finished children [s]."""
    own, children = (
        resource.getrusage(w) for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
    )
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def loads(result) -> str:
    """Model loads, and the loop's own rate (sum of simulated over sum of run wall times)."""
    records = result.records
    loaded = sum(not r["model_cached"] for r in records)
    run_wall = sum(r["run_wall_time_s"] or 0.0 for r in records)
    rate = sum(r["duration_s"] for r in records) / run_wall
    return f"{loaded} model loads, loop alone {rate:.2f} sim s/wall s per worker"


def main() -> None:
    """Print the wall time and throughput of each way of running the sweep."""
    import distributed

    gains = int(sys.argv[1]) if len(sys.argv) > 1 else 4
    duration = float(sys.argv[2]) if len(sys.argv) > 2 else 10.0
    study = study_with(gains, duration)
    rows = len(sweep_rows(study))
    results: list[tuple[str, float, float, float, str]] = []
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        cpu = cpu_seconds()
        wall, simulated = plain_loop(study, root / "loop")
        results.append(
            ("plain loop, 1 process (reloads)", wall, simulated, cpu_seconds() - cpu, "")
        )
        for workers in (1, 2):
            cpu = cpu_seconds()
            result = run_sweep(study, root / f"local{workers}", workers=workers, progress=False)
            name = f"local processes x{workers}"
            used = cpu_seconds() - cpu
            results.append((name, result.wall_time_s, result.simulated_s, used, loads(result)))
        for workers in (1, 2):
            cpu = cpu_seconds()
            started = time.perf_counter()
            cluster = distributed.LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
            )
            client, executor = dask_executor(cluster)
            start_s = time.perf_counter() - started
            try:
                result = run_sweep(
                    study, root / f"dask{workers}", executor=executor, progress=False
                )
            finally:
                client.close()
                cluster.close()
            used = cpu_seconds() - cpu  # the cluster's start and stop included
            note = f"{loads(result)}; cluster start {start_s:.1f} s apart"
            name = f"Dask LocalCluster x{workers}"
            results.append((name, result.wall_time_s, result.simulated_s, used, note))
    base = results[1][2] / results[1][1]
    print(f"{rows} runs of {results[0][2] / rows:.1f} s simulated ({results[0][2]:.0f} s in all)")
    header = ("wall s", "sim s/wall s", "vs local x1", "sim s/CPU s")
    print(f"{'way':32s} " + " ".join(f"{h:>12s}" for h in header))
    for name, wall, simulated, used, note in results:
        rate = simulated / wall
        figures = f"{wall:12.1f} {rate:12.2f} {rate / base:11.2f}x {simulated / used:12.2f}"
        print(f"{name:32s} {figures}  {note}")
    print(f"load average during the runs: {os.getloadavg()[0]:.1f} (2 cores here)")


if __name__ == "__main__":
    main()
