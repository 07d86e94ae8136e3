"""Per-call cost of the DSO-VSA's per-tick methods (for the multi-joint simulator's budget).

Prints microseconds per call and each method's share of a 50 us tick budget; nothing asserted.
"""

import math
import timeit

from exo_vsa.actuator import DSOVSA, CascadePI


def main() -> None:
    """Time derivative, spring_torque, step (1 ms) and CascadePI.update / update_impedance."""
    actuator = DSOVSA(state=[0.0, 2.0, 0.0, 0.0])
    controller = CascadePI()
    state = actuator.state
    cases = {
        "DSOVSA.derivative": lambda: actuator.derivative(state, 0.5, 0.3, 0.01, 0.1),
        "DSOVSA.spring_torque": lambda: actuator.spring_torque(state, 0.01, 0.1),
        "DSOVSA.stiffness": lambda: actuator.stiffness(state),
        "DSOVSA.step(1 ms)": lambda: actuator.step(1e-3, 0.5, 0.3, 0.01, 0.0),
        "CascadePI.update": lambda: controller.update(80.0, 2.0, -1.0, 0.5, 0.01, 0.0),
        "CascadePI.update_impedance": lambda: controller.update_impedance(
            80.0, 0.0, 1.0, -1.0, 0.5, 0.01, 0.0
        ),
        "CascadePI.update (rigid)": lambda: controller.update(math.inf, 0.0, -1.0, 0.5, 0.01, 0.0),
    }
    for name, call in cases.items():
        count = 20000
        best = min(timeit.repeat(call, number=count, repeat=5)) / count * 1e6
        print(f"{name:<28} {best:6.2f} us/call  ({best / 50.0:5.1%} of a 50 us tick)")


if __name__ == "__main__":
    main()
