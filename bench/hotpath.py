"""Time the closed-loop simulator's per-tick hot paths, per call, against ``pinocchio.aba``.

Measures (``timeit``, best of several repeats, so a shared machine's noise inflates less):
``CascadePI.update_impedance``, ``DSOVSA.derivative``, ``DSOVSA.spring_gradient``, the merged
``DSOVSA.derivative_and_gradient`` (if present), ``ImpedanceTarget`` construction (a joint-torque
target with zero K_d, and one with a K_d seen before), ``ImpedanceAllocator.solve`` along a moving
posture, and ``pinocchio.aba`` in the same run. Prints microseconds per call and the ratio to
``aba`` (compare ratios across machines, not absolute numbers). ``--json`` prints one object.

Run: ``.venv/bin/python bench/hotpath.py [--json]``.
"""

from __future__ import annotations

import argparse
import json
import math
import timeit
from typing import Any

import numpy as np
import pinocchio as pin

from exo_vsa.actuator import DSOVSA, CascadePI
from exo_vsa.allocation import ImpedanceAllocator, ImpedanceTarget
from exo_vsa.robot import load_exoskeleton


def per_call(function: Any, number: int, repeat: int = 7) -> float:
    """Best-of-``repeat`` time of one call [us]."""
    return min(timeit.repeat(function, number=number, repeat=repeat)) / number * 1e6


def run() -> dict[str, Any]:
    """Time every hot path once; return microseconds per call and ratios to ``aba``."""
    exo = load_exoskeleton()
    q0 = np.asarray(exo.neutral(), dtype=float)
    results: dict[str, float] = {}

    # one actuator in a stiffness-changing, deflected state
    controller = CascadePI()
    actuator = DSOVSA(state=[0.01, 1.2, 0.05, 0.1])
    phi_1, phi_2 = actuator.motor_angles(actuator.state)
    for _ in range(50):
        controller.update_impedance(300.0, 0.02, 1.5, phi_1, phi_2, 0.03, 0.1)
    state = actuator.state
    results["update_impedance_us"] = per_call(
        lambda: controller.update_impedance(300.0, 0.02, 1.5, phi_1, phi_2, 0.03, 0.1), 20000
    )
    results["derivative_us"] = per_call(
        lambda: actuator.derivative(state, 1.0, -0.5, 0.03, 0.1), 20000
    )
    results["spring_gradient_us"] = per_call(lambda: actuator.spring_gradient(state, 0.03), 20000)
    merged = getattr(actuator, "derivative_and_gradient", None)
    if merged is not None:
        results["derivative_and_gradient_us"] = per_call(
            lambda: merged(state, 1.0, -0.5, 0.03, 0.1), 20000
        )

    torque = np.array([1.0, -2.0, 0.5, 3.0])
    results["target_joint_torque_us"] = per_call(lambda: ImpedanceTarget(joint_torque=torque), 5000)
    stiffness = np.diag([1500.0, 300.0, 800.0])
    results["target_cartesian_cached_us"] = per_call(
        lambda: ImpedanceTarget(cartesian_stiffness=stiffness, joint_torque=torque), 5000
    )

    # allocator along a moving posture, a new target each solve (the simulator's pattern)
    allocator = ImpedanceAllocator(exo)
    ticks = 600
    postures = [q0 + 0.3 * np.sin(0.01 * k + np.arange(4)) for k in range(ticks)]
    targets = []
    for k in range(ticks):
        angle = 0.005 * k
        c, s = math.cos(angle), math.sin(angle)
        rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        targets.append(
            ImpedanceTarget(
                cartesian_stiffness=rotation @ np.diag([1500.0, 300.0, 800.0]) @ rotation.T,
                joint_torque=torque * (1.0 + 0.2 * math.sin(0.02 * k)),
            )
        )
    joint_targets = [ImpedanceTarget(joint_torque=torque * (1.0 + 0.001 * k)) for k in range(ticks)]

    def solve_all(targets_: list) -> None:
        for q, target in zip(postures, targets_, strict=True):
            allocator.solve(q, target)

    solve_all(targets)  # warm up (OSQP set-up, first ticks)
    results["solve_cartesian_us"] = per_call(lambda: solve_all(targets), 1, repeat=5) / ticks
    allocator.reset()
    solve_all(joint_targets)
    results["solve_joint_torque_us"] = (
        per_call(lambda: solve_all(joint_targets), 1, repeat=5) / ticks
    )

    data = exo.model.createData()
    v, tau = np.zeros(exo.model.nv), np.zeros(exo.model.nv)
    results["aba_us"] = per_call(lambda: pin.aba(exo.model, data, q0, v, tau), 20000)
    aba = results["aba_us"]
    ratios = {name.replace("_us", "_over_aba"): value / aba for name, value in results.items()}
    return {**results, **ratios}


def main() -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    results = run()
    if args.json:
        print(json.dumps(results, indent=2))
        return
    for name, value in results.items():
        if name.endswith("_us"):
            ratio = results[name.replace("_us", "_over_aba")]
            print(f"{name[:-3]:<28} {value:9.2f} us   {ratio:7.2f} x aba")


if __name__ == "__main__":
    main()
