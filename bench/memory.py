"""Memory of a long run: the log stays bounded (decimated) however long the simulation.

Runs the transparent task for an hour of simulated time (default) and prints the process's
resident memory every simulated minute, the log's rows and stride at the end. Not a test (it
takes a few minutes); ``make bench`` runs it.

Run: ``.venv/bin/python bench/memory.py [--duration S] [--json]``.
"""

from __future__ import annotations

import argparse
import json

import psutil

from exo_vsa.robot import load_exoskeleton
from exo_vsa.sim import SimSettings, Simulator
from exo_vsa.tasks import TASKS


def main() -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=3600.0, help="simulated time [s]")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    process = psutil.Process()
    exo = load_exoskeleton()
    sim = Simulator(exo, TASKS["transparent"](), settings=SimSettings(progress=False),
                    duration=args.duration)  # fmt: skip
    start = process.memory_info().rss
    samples = []
    minute = round(60.0 / sim.dt)
    for k in range(round(args.duration / sim.dt)):
        sim.step()
        if k % minute == minute - 1:
            samples.append((sim.t, process.memory_info().rss))
    log = sim.log()
    result = {
        "duration_s": args.duration,
        "rss_start_MB": start / 1e6,
        "rss_after_first_minute_MB": samples[0][1] / 1e6 if samples else None,
        "rss_max_MB": max(rss for _, rss in samples) / 1e6 if samples else None,
        "rss_end_MB": process.memory_info().rss / 1e6,
        "log_rows": len(log),
        "log_stride": log.metrics["log_stride"],
        "buffer_MB": sim.recorder.rows.nbytes / 1e6,
    }
    if args.json:
        print(json.dumps(result))
        return
    print(
        f"{args.duration:g} s simulated: resident memory {result['rss_start_MB']:.0f} MB at the "
        f"start, {result['rss_max_MB']:.0f} MB at most, {result['rss_end_MB']:.0f} MB at the "
        f"end; the log keeps {result['log_rows']} rows (every {result['log_stride']} ticks, "
        f"buffer {result['buffer_MB']:.0f} MB)"
    )


if __name__ == "__main__":
    main()
