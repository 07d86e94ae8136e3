"""Time the impedance allocator: OSQP update+solve per tick, warm-started, 4 joints.

Prints the median and p99 of the update+solve wall time (through the allocator's OSQP adapter)
and of the whole ``solve()`` call, OSQP's own reported update+solve time, and the same run's
``pinocchio.aba`` time, with their ratios (machines are shared and noisy: compare ratios, not
absolute numbers). ``--json`` prints one JSON object.

Run: ``.venv/bin/python bench/allocator.py [--ticks N] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import pinocchio as pin

from exo_vsa.allocation import ImpedanceAllocator, ImpedanceTarget
from exo_vsa.robot import load_exoskeleton


def time_aba(exo, q: np.ndarray, repeats: int = 20000) -> float:
    """Median wall time of one ``pinocchio.aba`` call [s]."""
    data = exo.model.createData()
    v, tau = np.zeros(exo.model.nv), np.zeros(exo.model.nv)
    samples = np.empty(repeats)
    for k in range(repeats):
        start = time.perf_counter()
        pin.aba(exo.model, data, q, v, tau)
        samples[k] = time.perf_counter() - start
    return float(np.median(samples))


def run(ticks: int) -> dict:
    """Allocate along a slow reaching motion with a rotating anisotropic target."""
    exo = load_exoskeleton()
    allocator = ImpedanceAllocator(exo)
    q0 = exo.neutral()
    period = allocator.settings.period
    update_solve, total, iterations = np.empty(ticks), np.empty(ticks), np.empty(ticks)
    own = np.empty(ticks)  # OSQP's own update + solve time [s]
    failures = 0
    for k in range(ticks):
        t = k * period
        q = q0 + 0.3 * np.sin(2 * np.pi * 0.2 * t + np.arange(4))
        angle = 0.5 * t
        rotation = np.array(
            [[np.cos(angle), -np.sin(angle), 0.0], [np.sin(angle), np.cos(angle), 0.0], [0, 0, 1]]
        )
        stiffness = rotation @ np.diag([1500.0, 300.0, 800.0]) @ rotation.T  # [N/m]
        target = ImpedanceTarget(
            cartesian_stiffness=stiffness,
            joint_torque=exo.gravity(q)[list(exo.v_indices)] * 0.5,  # [N·m]
        )
        allocation = allocator.solve(q, target)
        update_solve[k] = allocation.osqp_time
        total[k] = allocation.solve_time
        iterations[k] = allocation.iterations
        own[k] = allocator.solution.update_time + allocator.solution.solve_time
        failures += int(allocation.fallback)
    warm = slice(min(100, ticks // 10), None)  # skip the set-up and the first ticks
    aba = time_aba(exo, q0)
    median, p99 = np.median(update_solve[warm]), np.percentile(update_solve[warm], 99)
    return {
        "ticks": ticks,
        "median_us": median * 1e6,
        "p99_us": p99 * 1e6,
        "solve_call_median_us": float(np.median(total[warm]) * 1e6),
        "solve_call_p99_us": float(np.percentile(total[warm], 99) * 1e6),
        "aba_us": aba * 1e6,
        "median_over_aba": median / aba,
        "solve_call_over_aba": float(np.median(total[warm]) / aba),
        "osqp_own_median_us": float(np.median(own[warm]) * 1e6),
        # the allocator's own work: the solve() call less OSQP's own update and solve time
        "solve_call_minus_osqp_median_us": float(np.median((total - own)[warm]) * 1e6),
        "solve_call_minus_osqp_over_aba": float(np.median((total - own)[warm]) / aba),
        "iterations_median": float(np.median(iterations[warm])),
        "failures": failures,
        "refreshes": int(getattr(allocator.solver, "refreshes", 0)),
    }


def main() -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--ticks", type=int, default=5000)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    result = run(args.ticks)
    if args.json:
        print(json.dumps(result))
        return
    print(f"allocator, {result['ticks']} warm-started ticks (4 joints, 8 variables, 24 rows)")
    print(
        f"  OSQP update+solve: median {result['median_us']:.1f} us, p99 {result['p99_us']:.1f} us"
        f"  ({result['median_over_aba']:.1f} x aba); OSQP's own update+solve time: median"
        f" {result['osqp_own_median_us']:.1f} us"
    )
    print(
        f"  whole solve() call: median {result['solve_call_median_us']:.1f} us,"
        f" p99 {result['solve_call_p99_us']:.1f} us ({result['solve_call_over_aba']:.1f} x aba)"
    )
    print(
        f"  pinocchio.aba: {result['aba_us']:.2f} us; iterations median "
        f"{result['iterations_median']:.0f}; failures {result['failures']}; fresh OSQP set-ups "
        f"after an iteration-limit stall {result['refreshes']}"
    )
    ratio = result["solve_call_minus_osqp_over_aba"]
    print(
        f"  budget: solve() minus OSQP's own time {result['solve_call_minus_osqp_median_us']:.1f}"
        f" us = {ratio:.1f} x aba (median; budget <= 5): {'met' if ratio <= 5.0 else 'NOT met'}"
    )


if __name__ == "__main__":
    main()
