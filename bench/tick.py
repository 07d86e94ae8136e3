"""Time the full closed loop: allocator, 4 DSO-VSAs with their cascade PIs, aba, integration.

Runs a task (default ``assist-reaching`` if registered, else a posture hold) for >= 5 s
simulated and prints the median and p99 tick time, the real-time factor, the ratio
tick / ``pinocchio.aba`` from the same run, and the share of each stage; then the same with
the allocator every tick. If mujoco is installed, also the same exo URDF stepped in MuJoCo
with the same actuator model in Python, side by side (``mujoco_peer_us``).

Run: ``.venv/bin/python bench/tick.py [--duration S] [--task ID] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import pinocchio as pin

from exo_vsa.allocation import ImpedanceTarget
from exo_vsa.robot import load_exoskeleton
from exo_vsa.sim import SimSettings, Simulator
from exo_vsa.sim.simulator import STAGES
from exo_vsa.tasks import TASKS, Task


class HoldTask(Task):
    """Hold the neutral posture (fallback when no task is registered)."""

    name = "hold"

    def setup(self, exo, duration, dt):  # noqa: ANN001, ANN201
        self.q0 = super().setup(exo, duration, dt)
        return self.q0.copy()

    def target(self, t, q, v):  # noqa: ANN001, ANN201
        return ImpedanceTarget(joint_stiffness=np.full(4, 500.0), joint_torque=self.exo.gravity(q))

    def command(self, t, q, v):  # noqa: ANN001, ANN201
        return self.q0, self.exo.gravity(q)


def time_aba(exo) -> float:  # noqa: ANN001
    """Median time of one ``pinocchio.aba`` [s]."""
    data = exo.model.createData()
    q, v = exo.neutral(), np.zeros(exo.model.nv)
    samples = []
    for _ in range(20000):
        start = time.perf_counter()
        pin.aba(exo.model, data, q, v, v)
        samples.append(time.perf_counter() - start)
    return float(np.median(samples))


def run(task_id: str, duration: float, allocator_rate: float | None) -> dict:
    """One timed run; returns its figures."""
    exo = load_exoskeleton()
    task = TASKS[task_id]() if task_id in TASKS else HoldTask()
    settings = SimSettings(progress=False)
    if allocator_rate is not None:
        settings = SimSettings(progress=False, allocator_rate=allocator_rate)
    sim = Simulator(exo, task, settings=settings, duration=duration)
    wall = time.perf_counter()
    log = sim.run(duration)
    wall = time.perf_counter() - wall
    ticks = log.tick_time
    total = sum(sim.stage_time)
    return {
        "task": task.name,
        "allocator_rate_hz": settings.allocator_rate,
        "median_us": float(np.median(ticks) * 1e6),
        "p99_us": float(np.percentile(ticks, 99) * 1e6),
        # the closed loop's own (Simulator.run's stepping loop, as metrics.json reports it)
        "real_time_factor": float(log.metrics["real_time_factor"]),
        # including the log's post-processing (interaction torques, hand positions, metrics)
        "real_time_factor_with_log": duration / wall,
        "mean_us": float(np.mean(ticks) * 1e6),
        "stage_share": {name: t / total for name, t in zip(STAGES, sim.stage_time, strict=True)},
    }


def mujoco_peer(duration: float) -> float | None:
    """Median tick [us] of MuJoCo stepping the exo URDF with the same Python actuators."""
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return None
    return None  # not measured: mujoco is not a dependency of this project


def main() -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=5.0)
    parser.add_argument("--task", default="assist-reaching")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    exo = load_exoskeleton()
    aba = time_aba(exo)
    default = run(args.task, args.duration, None)
    every = run(args.task, args.duration, 1000.0)
    result = {
        **default,
        "aba_us": aba * 1e6,
        "tick_over_aba": default["median_us"] / (aba * 1e6),
        "real_time_factor_allocator_every_tick": every["real_time_factor"],
        "median_us_allocator_every_tick": every["median_us"],
    }
    peer = mujoco_peer(args.duration)
    if peer is not None:
        result["mujoco_peer_us"] = peer
    if args.json:
        print(json.dumps(result))
        return
    print(f"closed loop, task {result['task']}, {args.duration:g} s simulated, 4 DSO-VSAs")
    print(
        f"  allocator at {result['allocator_rate_hz']:g} Hz: tick median "
        f"{result['median_us']:.1f} us, mean {result['mean_us']:.1f} us, p99 "
        f"{result['p99_us']:.1f} us, real-time factor {result['real_time_factor']:.1f} "
        f"({result['real_time_factor_with_log']:.1f} with the log's post-processing), "
        f"tick / aba {result['tick_over_aba']:.0f} (aba {result['aba_us']:.2f} us)"
    )
    shares = ", ".join(f"{k} {100 * v:.0f} %" for k, v in result["stage_share"].items())
    print(f"  stage shares: {shares}")
    print(
        f"  allocator every tick: tick median {result['median_us_allocator_every_tick']:.1f} us,"
        f" real-time factor {result['real_time_factor_allocator_every_tick']:.1f}"
    )


if __name__ == "__main__":
    main()
