"""Wall time of ``exo-vsa demo assist-reaching`` (10 s simulated, the default plots and the HTML
replay), with its phases; optionally interleaved with another source tree (before/after).

    python bench/demo.py [--runs 3] [--against OTHER_TREE] [--json]

Each run is a fresh process (``python -m exo_vsa.cli demo assist-reaching --out D --html
D/replay.html``) with this tree (or ``--against``'s) first on ``PYTHONPATH``; one untimed run of
each tree first fills its kernel cache (warm runs are what is measured). Phases, from
timestamps taken inside the child (the functions named are wrapped, nothing else changes):

- ``start+imports``: interpreter start and ``import exo_vsa.cli``;
- ``model+setup``: to the start of the run (task, model, ``Simulator``; the output workers'
  fork);
- ``first tick`` and ``loop``: ``metrics.json``'s ``first_tick_s`` and ``duration_s /
  real_time_factor``;
- ``save``: ``SimLog.save`` (``log.npz``, ``metrics.json``);
- ``outputs after the log``: from the saved log to the plots and replay written (waiting for
  the workers);
- ``rest``: the summary printed and the process's exit.

Beside them ``cpu (all processes)``: user + system time of the command and its workers (less
sensitive than the wall time to other work on a shared machine). Shares are of the run's wall
time; min / median over ``--runs``. Timing only: never asserted.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]

#: The child: timestamps around the phases, then the demo command itself.
CHILD = r"""
import json, sys, time
marks = {"start": float(sys.argv[1])}
import exo_vsa.cli
marks["imported"] = time.time()
marks["package"] = exo_vsa.cli.__file__
from exo_vsa.cli import _guarded
from exo_vsa.sim.log import SimLog
def wrap(owner, name, key):
    inner = getattr(owner, name)
    def timed(*args, **kwargs):
        marks.setdefault(key + "_in", time.time())
        try:
            return inner(*args, **kwargs)
        finally:
            marks[key + "_out"] = time.time()
    setattr(owner, name, timed)
wrap(_guarded, "run_reporting", "run")
wrap(SimLog, "save", "save")
marks_file = sys.argv[2]
sys.argv = ["exo-vsa", *sys.argv[3:]]
exo_vsa.cli.main()  # as the console script calls it
marks["main_out"] = time.time()
with open(marks_file, "w") as handle:
    json.dump(marks, handle)
"""


def run_once(tree: Path, folder: Path) -> dict[str, float]:
    """One demo run with ``tree`` first on the path: its wall time and phases [s]."""
    folder.mkdir(parents=True, exist_ok=True)
    marks_file = folder / "marks.json"
    argv = ["demo", "assist-reaching", "--out", str(folder), "--html", str(folder / "replay.html")]
    env = {**os.environ, "PYTHONPATH": str(tree), "MPLBACKEND": "Agg"}
    cpu_before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.time()
    subprocess.run(
        [sys.executable, "-c", CHILD, repr(start), str(marks_file), *argv],
        env=env,
        cwd=folder,  # not this tree: ``python -c`` puts the working folder first on the path
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    wall = time.time() - start
    cpu_after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (cpu_after.ru_utime - cpu_before.ru_utime) + (cpu_after.ru_stime - cpu_before.ru_stime)
    marks = json.loads(marks_file.read_text())
    if not Path(marks.pop("package")).is_relative_to(tree):
        raise RuntimeError(f"the run imported exo_vsa from outside {tree}")
    metrics = json.loads((folder / "metrics.json").read_text())
    loop = metrics["duration_s"] / metrics["real_time_factor"]
    first = metrics["first_tick_s"]
    return {
        "wall": wall,
        "cpu (all processes)": cpu,
        "start+imports": marks["imported"] - start,
        "model+setup": marks["run_in"] - marks["imported"],
        "first tick": first,
        "loop": loop,
        "save": marks["save_out"] - marks["save_in"],
        "run, other": marks["save_in"] - marks["run_in"] - first - loop,
        "outputs after the log": marks["main_out"] - marks["save_out"],
        "rest": wall - (marks["main_out"] - start),
    }


def summarise(name: str, runs: list[dict[str, float]]) -> dict[str, dict[str, float]]:
    """Min and median of every phase over ``runs``; printed as seconds and shares."""
    table = {
        key: {"min": min(r[key] for r in runs), "median": statistics.median(r[key] for r in runs)}
        for key in runs[0]
    }
    wall = table["wall"]["median"]
    print(f"{name}: wall {table['wall']['min']:.2f} / {wall:.2f} s (min / median of {len(runs)})")
    for key, value in table.items():
        if key == "cpu (all processes)":
            print(f"  {key:<24} {value['min']:6.3f} / {value['median']:6.3f} s")
        elif key != "wall":
            share = 100.0 * value["median"] / wall
            print(f"  {key:<24} {value['min']:6.3f} / {value['median']:6.3f} s  {share:5.1f} %")
    return table


def main() -> None:
    """Interleaved warm runs of this tree (and ``--against``'s); print or dump the phases."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--against", type=Path, help="another source tree (the 'before')")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    trees = {"this tree": HERE}
    if args.against is not None:
        trees = {"against": args.against.resolve(), **trees}
    runs: dict[str, list[dict[str, float]]] = {name: [] for name in trees}
    with tempfile.TemporaryDirectory(prefix="exo_vsa-bench-demo-") as scratch:
        for tree in trees.values():  # warm each tree's kernel cache, untimed
            run_once(tree, Path(scratch) / "warm")
        for _ in range(args.runs):
            for name, tree in trees.items():
                runs[name].append(run_once(tree, Path(scratch) / name.replace(" ", "_")))
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"exo-vsa demo assist-reaching, 10 s, plots and replay; load average {load:.1f}")
    tables = {name: summarise(name, value) for name, value in runs.items()}
    if args.json:
        print(json.dumps(tables, indent=2))


if __name__ == "__main__":
    main()
