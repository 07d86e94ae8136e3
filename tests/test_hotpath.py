"""Equivalence of the optimised per-tick hot paths with the unoptimised code's recorded outputs.

``tests/data/hotpath_reference.npz`` was written by :func:`record_actuator` on commit abf046d
(before the hot paths were optimised): a 2,000-tick CascadePI + DSOVSA closed loop with varying
commands (including rejected ones) and 500 ticks of the coupled baseline. (Its ``allocator``
array is no longer read: the allocator is checked by properties in ``test_allocator.py``, its
buffers against an independent assembly and its solutions against scipy.)
Regenerate only for an intended behaviour change: ``.venv/bin/python tests/test_hotpath.py``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from exo_vsa.actuator import DSOVSA, CascadePI
from exo_vsa.actuator.coupled import CoupledCascadePI, CoupledVSA

REFERENCE = Path(__file__).parent / "data" / "hotpath_reference.npz"
RTOL = 1e-12


def command(k: int) -> tuple[float, float, float]:
    """Tick k's (stiffness [N·m/rad], equilibrium [rad], feed-forward torque [N·m])."""
    t = 1e-3 * k
    stiffness = 5.0 + 400.0 * (0.5 + 0.5 * math.sin(2.0 * t))
    if 600 <= k < 700:
        stiffness = math.inf  # rigid mode
    if k % 397 == 0:
        stiffness = math.nan  # rejected: the last valid command is held
    equilibrium = 0.2 * math.sin(3.0 * t)
    torque = 3.0 * math.sin(5.0 * t) + (30.0 if 1200 <= k < 1300 else 0.0)  # envelope cut
    return stiffness, equilibrium, torque


def record_actuator(ticks: int = 2000, coupled: bool = False) -> np.ndarray:
    """Closed loop: CascadePI.update_impedance -> DSOVSA.derivative (explicit Euler, 0.1 ms
    substeps) with a link moving on a prescribed path; one row of floats per tick. ``coupled``
    runs the coupled baseline (subclasses overriding the spring and set-point laws)."""
    controller = CoupledCascadePI() if coupled else CascadePI()
    actuator = (CoupledVSA if coupled else DSOVSA)(state=[0.0, 0.3, 0.0, 0.0])
    resolution = actuator.params.encoder_resolution
    rows = np.empty((ticks, 17))
    substeps = 10
    h = controller.dt / substeps
    for k in range(ticks):
        t = 1e-3 * k
        q_out, v_out = 0.15 * math.sin(4.0 * t), 0.6 * math.cos(4.0 * t)
        phi_1, phi_2 = actuator.motor_angles(actuator.state)
        stiffness, equilibrium, torque = command(k)
        i1, i2, status = controller.update_impedance(
            stiffness,
            equilibrium,
            torque,
            resolution * math.floor(phi_1 / resolution),
            resolution * math.floor(phi_2 / resolution),
            q_out,
            v_out,
        )
        flags = (
            status.current_saturated,
            status.speed_saturated,
            status.envelope_cut,
            status.rejected,
            status.rigid,
            status.deflection_active,
        )
        state = actuator.state
        derivative, torque_link, contact = actuator.derivative(state, i1, i2, q_out, v_out)
        gradient = actuator.spring_gradient(state, q_out)
        rows[k] = (
            i1,
            i2,
            sum(float(flag) * 2.0**j for j, flag in enumerate(flags)),
            *controller.rate_references,
            *derivative,
            torque_link,
            float(contact),
            *gradient,
            *state[:2],
        )
        for _ in range(substeps):
            state = actuator.state
            rate = actuator.derivative(state, i1, i2, q_out, v_out)[0]
            actuator.state = [state[j] + h * rate[j] for j in range(4)]
    return rows


def assert_equal_to_reference(actual: np.ndarray, expected: np.ndarray) -> None:
    """Equal to 1e-12 relative (exact where the reference is zero or infinite)."""
    assert actual.shape == expected.shape
    finite = np.isfinite(expected)
    assert np.array_equal(actual[~finite], expected[~finite], equal_nan=True)
    scale = np.abs(expected[finite])
    error = np.abs(actual[finite] - expected[finite])
    assert (error <= RTOL * scale).all(), f"max relative error {np.max(error / (scale + 1e-300))}"


def test_actuator_loop_matches_unoptimised_recording():
    """2,000 closed-loop ticks (controller, derivative, gradient) equal the recorded ones."""
    assert_equal_to_reference(record_actuator(), np.load(REFERENCE)["actuator"])


def test_coupled_loop_matches_unoptimised_recording():
    """500 ticks of the coupled baseline (overridden laws keep their calls) equal the recording."""
    assert_equal_to_reference(record_actuator(500, coupled=True), np.load(REFERENCE)["coupled"])


@pytest.mark.parametrize("plant", [DSOVSA, CoupledVSA])
def test_merged_derivative_and_gradient_equal_the_separate_calls(plant):
    """derivative_and_gradient returns exactly derivative's and spring_gradient's values."""
    actuator = plant()
    rng = np.random.default_rng(7)
    for _ in range(1000):
        state = [float(x) for x in rng.uniform([-0.5, -0.1, -3, -3], [0.5, 3.3, 3, 3])]
        i1, i2, q, v = (float(x) for x in rng.uniform([-10, -10, -1, -3], [10, 10, 1, 3]))
        merged = actuator.derivative_and_gradient(state, i1, i2, q, v)
        derivative, torque, contact = actuator.derivative(state, i1, i2, q, v)
        assert merged == (derivative, torque, contact, *actuator.spring_gradient(state, q))


if __name__ == "__main__":
    np.savez_compressed(
        REFERENCE,
        actuator=record_actuator(),
        coupled=record_actuator(500, coupled=True),
    )
    print(f"wrote {REFERENCE}")
