"""What each feature costs per tick: the closed loop with one feature removed (or added) at a
time, interleaved in one run, against the default.

Features (issues 12-15): the compliant cuffs (off: the arm welded), the rendered damping
(off: the springs alone), the measured pivots (off: the allocator linearises at its own last
command), the safety supervisor (on: ``SupervisorSettings()``). The actuator-fidelity terms
(friction, backlash, voltage limits) live inside the compiled actuator kernels and cannot be
switched off without changing the kernels: their cost is inside ``kernel.control``.

Run: ``.venv/bin/python bench/features.py [--duration S] [--rounds N] [--json]``.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace

import numpy as np

from exo_vsa.robot import load_exoskeleton
from exo_vsa.safety.supervisor import SupervisorSettings
from exo_vsa.sim import SimSettings, Simulator
from exo_vsa.tasks import TASKS

#: (label, settings changes, supervisor on) of each variant; the first is the default.
VARIANTS = (
    ("default (cuffs, damping, measured pivots; no supervisor)", {}, False),
    ("cuffs off (arm welded)", {"cuffs": False}, False),
    ("rendered damping off", {"rendered_damping": False}, False),
    ("measured pivots off", {"measured_pivots": False}, False),
    ("supervisor on", {}, True),
)


def tick_times(task_id: str, duration: float, changes: dict, supervised: bool) -> np.ndarray:
    """The tick wall times [s] of one run (tick 0, the compile or cache load, left out)."""
    exo = load_exoskeleton()
    settings = replace(SimSettings(progress=False), **changes)
    supervisor = SupervisorSettings() if supervised else None
    sim = Simulator(
        exo, TASKS[task_id](), settings=settings, duration=duration, supervisor=supervisor
    )
    return sim.run(duration).tick_time[1:]


def main() -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=3.0)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--task", default="assist-reaching")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    for _, changes, supervised in VARIANTS:  # compile every path first
        tick_times(args.task, 0.05, changes, supervised)
    samples: dict[str, list[np.ndarray]] = {label: [] for label, _, _ in VARIANTS}
    for _ in range(args.rounds):
        for label, changes, supervised in VARIANTS:
            samples[label].append(tick_times(args.task, args.duration, changes, supervised))
    result = {}
    for label, runs in samples.items():
        ticks = np.concatenate(runs)
        result[label] = {
            "median_us": float(np.median(ticks) * 1e6),
            "mean_us": float(ticks.mean() * 1e6),
        }
    if args.json:
        print(json.dumps(result))
        return
    base = result[VARIANTS[0][0]]
    print(f"per-tick cost of each feature, {args.task}, {args.rounds} x {args.duration:g} s each")
    for label, figures in result.items():
        median, mean = figures["median_us"], figures["mean_us"]
        print(
            f"  {label}: median {median:.1f} us ({median - base['median_us']:+.1f}),"
            f" mean {mean:.1f} us ({mean - base['mean_us']:+.1f})"
        )


if __name__ == "__main__":
    main()
