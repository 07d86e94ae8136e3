"""Sweep scaling: a plain loop (the model reloaded every run) against exo_vsa.sweep on 1 and 2
local processes and on a Dask LocalCluster of 1 and 2 worker processes.

Run: ``.venv/bin/python bench/sweep.py [GAINS]``. The sweep is ``demos/study_example.toml``
with GAINS adaptation gains (default 4) for its two patients: 2 * GAINS runs of 2 s. Prints the
wall time of each way (pool or cluster start, worker imports and model loads included; a Dask
cluster's own start shown apart), the throughput in simulated seconds per wall second and its
ratio to one local worker. Measured on a shared machine: other load shows in the figures;
nothing here is asserted.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from exo_vsa.study import load_study, parse_study, run_study
from exo_vsa.sweep import dask_executor, run_sweep, sweep_rows

EXAMPLE = Path(__file__).resolve().parent.parent / "demos" / "study_example.toml"


def study_with(gains: int):
    """The example sweep with ``gains`` adaptation gains from 1e4 to 4e4 [N/m per m]."""
    document = dict(load_study(EXAMPLE).document)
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


def main() -> None:
    """Print the wall time and throughput of each way of running the sweep."""
    import distributed

    gains = int(sys.argv[1]) if len(sys.argv) > 1 else 4
    study = study_with(gains)
    rows = len(sweep_rows(study))
    results: list[tuple[str, float, float, str]] = []
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        wall, simulated = plain_loop(study, root / "loop")
        results.append(("plain loop, 1 process (reloads)", wall, simulated, ""))
        for workers in (1, 2):
            result = run_sweep(study, root / f"local{workers}", workers=workers, progress=False)
            results.append(
                (f"local processes x{workers}", result.wall_time_s, result.simulated_s, "")
            )
        for workers in (1, 2):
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
            note = f"cluster start {start_s:.1f} s apart"
            name = f"Dask LocalCluster x{workers}"
            results.append((name, result.wall_time_s, result.simulated_s, note))
    base = results[1][2] / results[1][1]
    print(f"{rows} runs of {results[0][2] / rows:.1f} s simulated ({results[0][2]:.0f} s in all)")
    print(f"{'way':34s} {'wall s':>7s} {'sim s/wall s':>13s} {'vs local x1':>12s}")
    for name, wall, simulated, note in results:
        rate = simulated / wall
        print(f"{name:34s} {wall:7.1f} {rate:13.2f} {rate / base:11.2f}x  {note}")


if __name__ == "__main__":
    main()
