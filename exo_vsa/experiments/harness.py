"""Closed loop of one DSO-VSA (plant, encoders, cascade PI) with a prescribed output motion.

The paper's bench holds the output with an F/T sensor or turns it slowly; here the output angle
is a prescribed function of time (``output(t) -> (q_out, v_out)``), the encoders quantise the
motor and output angles, and the controller runs at its rate with a zero-order hold.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from exo_vsa.actuator.controller import CascadePI
from exo_vsa.actuator.dynamics import DSOVSA
from exo_vsa.actuator.sensors import _quantise_unchecked

#: A command: time [s] -> (stiffness [N·m/rad], torque or torque_ff [N·m], equilibrium [rad]).
Command = Callable[[float], tuple[float, float, float]]
#: A prescribed output: time [s] -> (q_out [rad], v_out [rad/s]).
Output = Callable[[float], tuple[float, float]]


def held(_: float) -> tuple[float, float]:
    """The output held at 0 (the paper's F/T sensor)."""
    return 0.0, 0.0


@dataclass
class Trace:
    """Logged signals, one row per control tick (SI units).

    Attributes:
        time: [s]. pivot: true pivot l_s [m]. theta_pos: [rad]. deflection: q_out - theta_pos
        [rad]. torque: torque on the link [N·m]. ring_torque, sun_torque: gear drive torques
        n_i * kt_i * i_i [N·m]. currents: (N, 2) [A]. contact, envelope_cut, rejected: flags.
    """

    time: np.ndarray
    pivot: np.ndarray
    theta_pos: np.ndarray
    rate_pos: np.ndarray
    deflection: np.ndarray
    torque: np.ndarray
    ring_torque: np.ndarray
    sun_torque: np.ndarray
    currents: np.ndarray
    contact: np.ndarray
    envelope_cut: np.ndarray
    rejected: np.ndarray


def run(
    actuator: DSOVSA,
    controller: CascadePI,
    command: Command,
    duration: float,
    output: Output = held,
    impedance: bool = False,
    free_output: bool = False,
    resolution: float | None = None,
) -> Trace:
    """Simulate ``duration`` [s]; the plant is integrated by :meth:`DSOVSA.step` per tick.

    Args:
        actuator: Plant (its state is the initial state and is advanced).
        controller: Cascade PI (its ``dt`` is the tick).
        command: Time -> (stiffness, torque, equilibrium).
        duration: Simulated time [s].
        output: Prescribed output motion (ignored if ``free_output``).
        impedance: Use :meth:`CascadePI.update_impedance` instead of :meth:`CascadePI.update`.
        free_output: The output is unloaded and turns with the internal gear (q_out = theta_pos).
        resolution: Encoder resolution [rad/pulse]; default ``params.encoder_resolution``;
            0 for ideal sensors.
    """
    dt = controller.dt
    steps = int(round(duration / dt))
    res = actuator.params.encoder_resolution if resolution is None else resolution
    p = actuator.params
    m1, m2 = actuator.dynamics.motor_1, actuator.dynamics.motor_2
    rows = np.zeros((steps, 12))
    for k in range(steps):
        t = k * dt
        state = actuator.state
        if free_output:
            q_out, v_out = state[0], state[2]
        else:
            q_out, v_out = output(t)
        phi_1, phi_2 = actuator.motor_angles(state)
        stiffness, torque, equilibrium = command(t)
        q_meas = _quantise_unchecked(q_out, res)
        p1, p2 = _quantise_unchecked(phi_1, res), _quantise_unchecked(phi_2, res)
        if impedance:
            i1, i2, status = controller.update_impedance(
                stiffness, equilibrium, torque, p1, p2, q_meas, v_out
            )
        else:
            i1, i2, status = controller.update(stiffness, torque, p1, p2, q_meas, v_out)
        link_torque, contact = actuator.step(dt, i1, i2, q_out, 0.0 if free_output else v_out)
        if free_output:
            link_torque = 0.0
        s = actuator.state
        i1s = max(-m1.continuous_current, min(m1.continuous_current, i1))
        i2s = max(-m2.continuous_current, min(m2.continuous_current, i2))
        rows[k] = (
            t + dt,
            actuator.pivot(s),
            s[0],
            s[2],
            (s[0] if free_output else output(t + dt)[0]) - s[0],
            link_torque,
            p.ratio_ring * m1.torque_constant * i1s,
            p.ratio_sun * m2.torque_constant * i2s,
            i1,
            i2,
            float(contact) + 2.0 * float(status.envelope_cut),
            float(status.rejected),
        )
        if not math.isfinite(s[0]):
            break
    flags = rows[:, 10]
    return Trace(
        time=rows[:, 0],
        pivot=rows[:, 1],
        theta_pos=rows[:, 2],
        rate_pos=rows[:, 3],
        deflection=rows[:, 4],
        torque=rows[:, 5],
        ring_torque=rows[:, 6],
        sun_torque=rows[:, 7],
        currents=rows[:, 8:10],
        contact=(flags % 2) > 0.5,
        envelope_cut=flags >= 2.0,
        rejected=rows[:, 11] > 0.5,
    )
