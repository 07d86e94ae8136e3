"""Time the full closed loop: allocator, 4 DSO-VSAs with their cascade PIs, aba, integration.

Runs a task (default ``assist-reaching`` if registered, else a posture hold) for >= 5 s
simulated and prints the median and p99 tick time, the real-time factor, the ratio
tick / ``pinocchio.aba`` from the same run, and the share of each stage; then the same with
the allocator every tick. If mujoco is installed, also the same exo URDF stepped in MuJoCo
with the same actuator model in Python, side by side (``mujoco_peer_us``), and the MuJoCo peer
doing the same work through the same glue (``bench/mujoco_peer.py``, ``mujoco_same_work_us``).
Prints the speed budgets (issue 19) with the measured ratios, min and median of ``--runs``.

Run: ``.venv/bin/python bench/tick.py [--duration S] [--task ID] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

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
    total = sum(sim.timer.totals)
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
        "stage_share": {name: t / total for name, t in zip(STAGES, sim.timer.totals, strict=True)},
    }


def mujoco_peer(duration: float) -> dict | None:
    """The same exo + arm URDF stepped by MuJoCo, with the same actuator and controller kernels
    (``exo_vsa.sim.kernel.control`` / ``advance``) driving it through ``qfrc_applied``; and the
    Pinocchio simulator on the same posture hold, side by side. None if mujoco is missing.

    The peer holds the neutral posture at a fixed 500 N·m/rad with gravity feed-forward (no
    allocator, no patient); its springs are explicit (MuJoCo's Euler step at 1 ms), ours
    linearly implicit. Returns the medians of both loops and MuJoCo's ``mj_step`` alone [us],
    and the largest mass-matrix and gravity differences between the two engines.
    """
    try:
        import mujoco
    except ImportError:
        return None
    from exo_vsa.robot import Anthropometry
    from exo_vsa.robot.fit import fit_urdf
    from exo_vsa.robot.loader import default_urdf_path
    from exo_vsa.sim import kernel

    exo = load_exoskeleton()
    xml = fit_urdf(default_urdf_path().read_text(), Anthropometry(), attach_arm=True)
    model = mujoco.MjModel.from_xml_string(xml)
    model.opt.timestep = 1e-3
    data = mujoco.MjData(model)
    task = HoldTask()
    # the welded arm on both sides: MuJoCo loads the welded URDF (the cuffs' two chains are ours)
    welded = SimSettings(progress=False, limits=False, cuffs=False)
    sim = Simulator(exo, task, settings=welded, duration=1.0)
    # the engines agree on the rigid-body model (the same URDF)
    q_test = np.array([0.3, 0.5, 0.2, 1.0])
    data.qpos[:] = q_test
    mujoco.mj_forward(model, data)
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    reference = pin.crba(exo.model, exo.model.createData(), q_test)
    reference = np.triu(reference) + np.triu(reference, 1).T
    mass_error = float(np.abs(mass - reference).max())
    gravity_error = float(np.abs(data.qfrc_bias - exo.gravity(q_test)).max())
    # the peer loop: sensors, PIs, actuators (the simulator's kernels), MuJoCo for the links
    n, h = sim.n, sim.dt
    joints, links, bank = sim.joints, sim.links, sim.bank.arrays
    joints["stiffness"] = 500.0  # [N·m/rad]
    q_links, v_links, v_mid, tau = (links[name][0] for name in ("q", "v", "v_mid", "tau"))
    data.qpos[:] = sim.q
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    zeros, rows = np.zeros(n), sim.recorder.rows
    ticks, steps = [], []
    clock = time.perf_counter
    for k in range(round(duration / h)):
        start = clock()
        t = k * h
        q_links[:], v_links[:], v_mid[:] = data.qpos, data.qvel, data.qvel
        q_eq, torque_ff = task.command(t, q_links, v_links)
        kernel.control(
            bank, joints, links, q_eq, torque_ff, zeros, sim.kernel_settings, rows, 0, True
        )
        joints["spring"] = joints["torque"]  # explicit springs
        data.qfrc_applied[:] = tau + joints["torque"]
        before = clock()
        mujoco.mj_step(model, data)
        steps.append(clock() - before)
        kernel.advance(bank, joints, links, data.qacc, sim.kernel_settings, t, rows, 0)
        ticks.append(clock() - start)
    peer_error = float(np.abs(data.qpos - task.q0).max())
    # the Pinocchio simulator on the same hold (allocator at its default rate)
    ours = Simulator(
        exo, HoldTask(), settings=SimSettings(progress=False, cuffs=False), duration=duration
    )
    log = ours.run(duration)
    return {
        "mujoco_peer_us": float(np.median(ticks) * 1e6),
        "mujoco_step_us": float(np.median(steps) * 1e6),
        "pinocchio_hold_us": float(np.median(log.tick_time) * 1e6),
        "mujoco_hold_error_rad": peer_error,
        "pinocchio_hold_error_rad": float(np.abs(log.q[-1] - ours.task.q0).max()),
        "mass_matrix_difference": mass_error,
        "gravity_difference_Nm": gravity_error,
    }


#: The speed budgets (issue 19), as ratios to ``pin.aba`` measured in the same run.
BUDGETS = (
    ("median tick, allocator at its default rate", "tick_over_aba", 5.0),
    ("mean tick, allocator at its default rate", "mean_over_aba", 7.0),
    ("mean tick, allocator every tick", "mean_over_aba_allocator_every_tick", 30.0),
)


def _spread(values: list[float]) -> str:
    return f"min {min(values):.1f}, median {float(np.median(values)):.1f}"


def main() -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=5.0)
    parser.add_argument("--task", default="assist-reaching")
    parser.add_argument("--runs", type=int, default=3, help="runs of each loop (min/median)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    exo = load_exoskeleton()
    run(args.task, 0.05, None)  # compiles the kernels on a fresh install (cached after)
    defaults, everys, abas = [], [], []
    for _ in range(args.runs):  # interleaved, aba beside each pair: the same machine state
        abas.append(time_aba(exo))
        defaults.append(run(args.task, args.duration, None))
        everys.append(run(args.task, args.duration, 1000.0))
    pick = int(np.argsort([d["median_us"] for d in defaults])[len(defaults) // 2])
    default, every, aba = defaults[pick], everys[pick], abas[pick]  # the median run
    result = {
        **default,
        "aba_us": aba * 1e6,
        "tick_over_aba": default["median_us"] / (aba * 1e6),
        "mean_over_aba": default["mean_us"] / (aba * 1e6),
        "real_time_factor_allocator_every_tick": every["real_time_factor"],
        "median_us_allocator_every_tick": every["median_us"],
        "mean_us_allocator_every_tick": every["mean_us"],
        "mean_over_aba_allocator_every_tick": every["mean_us"] / (aba * 1e6),
        "runs": {
            "median_us": [d["median_us"] for d in defaults],
            "mean_us": [d["mean_us"] for d in defaults],
            "median_us_allocator_every_tick": [e["median_us"] for e in everys],
            "mean_us_allocator_every_tick": [e["mean_us"] for e in everys],
            "aba_us": [a * 1e6 for a in abas],
            "tick_over_aba": [
                d["median_us"] / (a * 1e6) for d, a in zip(defaults, abas, strict=True)
            ],
            "mean_over_aba": [
                d["mean_us"] / (a * 1e6) for d, a in zip(defaults, abas, strict=True)
            ],
            "mean_over_aba_allocator_every_tick": [
                e["mean_us"] / (a * 1e6) for e, a in zip(everys, abas, strict=True)
            ],
        },
    }
    peer = mujoco_peer(args.duration)
    result["mujoco_same_work_us"] = None  # the contract key, null without mujoco
    if peer is not None:
        result.update(peer)
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from mujoco_peer import compare

        same = compare(args.task, args.duration)
        result.update(
            mujoco_same_work_us=same["mujoco_same_work_us"],
            mujoco_same_work_mean_us=same["mujoco_same_work_mean_us"],
            welded_median_us=same["median_us"],
            welded_mean_us=same["mean_us"],
            ours_over_mujoco=same["ours_over_mujoco"],
            ours_step_error_rad=same["ours_step_error_rad"],
            mujoco_step_error_rad=same["mujoco_step_error_rad"],
        )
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
    print(
        f"  {args.runs} runs: tick / aba {_spread(result['runs']['tick_over_aba'])}; mean / aba "
        f"{_spread(result['runs']['mean_over_aba'])}; allocator every tick, mean / aba "
        f"{_spread(result['runs']['mean_over_aba_allocator_every_tick'])}"
    )
    print("  budgets (ratio to aba in the same run, the median run):")
    for label, key, limit in BUDGETS:
        verdict = "met" if result[key] <= limit else "NOT met"
        print(f"    {label}: {result[key]:.1f} (budget <= {limit:g}): {verdict}")
    if result["mujoco_same_work_us"] is not None:
        ratio, verdict = (
            result["ours_over_mujoco"],
            "met" if result["ours_over_mujoco"] >= 1.5 else "NOT met",
        )
        print(
            f"    MuJoCo peer doing the same work (welded arm, bench/mujoco_peer.py): "
            f"{result['mujoco_same_work_us']:.1f} us against ours "
            f"{result['welded_median_us']:.1f} us: ours {ratio:.2f}x as fast (budget >= 1.5): "
            f"{verdict}; RMS error against an 8x smaller step of its own: ours "
            f"{result['ours_step_error_rad']:.1e} rad, "
            f"peer {result['mujoco_step_error_rad']:.1e} rad"
        )
    if peer is None:
        print("  mujoco peer: not measured (mujoco is not installed; pip install mujoco)")
    else:
        print(
            f"  posture hold, same URDF and actuator kernels: MuJoCo peer tick median "
            f"{peer['mujoco_peer_us']:.1f} us (mj_step {peer['mujoco_step_us']:.1f} us), "
            f"Pinocchio simulator {peer['pinocchio_hold_us']:.1f} us; held within "
            f"{peer['mujoco_hold_error_rad']:.2e} / {peer['pinocchio_hold_error_rad']:.2e} rad; "
            f"engines' mass matrices differ by {peer['mass_matrix_difference']:.1e} kg·m^2, "
            f"gravity by {peer['gravity_difference_Nm']:.1e} N·m"
        )


if __name__ == "__main__":
    main()
