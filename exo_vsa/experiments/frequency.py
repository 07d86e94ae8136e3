"""The torque loop's frequency response and the torque-speed envelope, from the actuator model.

:func:`torque_frequency_response`: one DSO-VSA with its cascade PI, output held (the paper's F/T
sensor bench, :mod:`exo_vsa.experiments.harness`), ideal encoders, at a constant stiffness; the
torque command is a small multisine (equal amplitudes, Schroeder phases, every component an
integer number of periods in the analysis window) about zero. Gain and phase of the link torque
against the command at each component, from the window's discrete Fourier transform. A
simulated small-signal response of the nonlinear model (saturations inactive at this amplitude),
not a linearisation.

:func:`torque_speed_envelope`: the output torque the two motors can hold at each output speed
when both turn with the output (constant stiffness): each motor's current window, the
continuous current and, when its parameters carry a supply voltage and a winding resistance
(``supply_voltage``, ``resistance``), the back-EMF limit ``(V - k_e w) / R``, through the ring's
and the sun's share of the load (``alpha``, ``1 - alpha``), cut at the controller's speed
limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from exo_vsa.actuator.controller import CascadePI
from exo_vsa.actuator.dynamics import DSOVSA, DynamicsParams, series_stiffness
from exo_vsa.actuator.params import DSOVSAParams
from exo_vsa.experiments.harness import run

#: Multisine components [Hz] (multiples of 1 / ANALYSIS_WINDOW).
BODE_FREQUENCIES = (0.5, 1.0, 2.0, 3.0, 5.0, 8.0, 12.0, 20.0, 30.0, 50.0)
#: Analysis window [s] and settling time before it [s].
ANALYSIS_WINDOW, SETTLE_TIME = 2.0, 0.5


@dataclass(frozen=True)
class FrequencyResponse:
    """Torque command -> link torque at one stiffness.

    Attributes:
        pivot: Pivot position [m].
        stiffness: Series stiffness at that pivot [N·m/rad].
        frequency: (F,) [Hz].
        gain: (F,) |torque / command| [-].
        phase_deg: (F,) phase of torque against command [deg], unwrapped.
        amplitude: Amplitude of each component [N·m].
    """

    pivot: float
    stiffness: float
    frequency: np.ndarray
    gain: np.ndarray
    phase_deg: np.ndarray
    amplitude: float

    @property
    def bandwidth_hz(self) -> float:
        """First frequency [Hz] where the gain falls below -3 dB (linear interpolation in
        log frequency); NaN if it stays above within the band."""
        db = 20 * np.log10(self.gain)
        below = np.flatnonzero(db < -3.0)
        if not below.size or below[0] == 0:
            return math.nan
        i = below[0]
        f0, f1 = np.log10(self.frequency[i - 1]), np.log10(self.frequency[i])
        x = (-3.0 - db[i - 1]) / (db[i] - db[i - 1])
        return float(10 ** (f0 + x * (f1 - f0)))


def torque_frequency_response(
    pivot: float,
    params: DSOVSAParams | None = None,
    amplitude: float = 0.3,
    frequencies: tuple[float, ...] = BODE_FREQUENCIES,
) -> FrequencyResponse:
    """Simulate the held-output torque loop at ``pivot`` [m] (module docstring).

    Args:
        pivot: Pivot position [m] (sets the stiffness).
        params: Actuator parameters (default the paper's prototype).
        amplitude: Each multisine component's amplitude [N·m].
        frequencies: Components [Hz], multiples of ``1 / ANALYSIS_WINDOW``.
    """
    p = params or DSOVSAParams()
    dyn = DynamicsParams()
    stiffness = series_stiffness(p, dyn, pivot)
    freqs = np.asarray(frequencies, dtype=float)
    count = len(freqs)
    phases = -math.pi * np.arange(count) * (np.arange(count) + 1) / count  # Schroeder

    def command(t: float) -> tuple[float, float, float]:
        return stiffness, float(amplitude * np.sin(2 * math.pi * freqs * t + phases).sum()), 0.0

    angle = math.acos(1.0 - pivot / p.internal_gear_radius)
    actuator = DSOVSA(p, state=[0.0, angle, 0.0, 0.0])
    controller = CascadePI(p, dyn)
    trace = run(actuator, controller, command, SETTLE_TIME + ANALYSIS_WINDOW, resolution=0.0)
    # The trace's row k holds the torque after tick k, i.e. at t = (k + 1) dt: compare against
    # the command at the same instants (the zero-order hold's half tick stays in the phase).
    window = trace.time > SETTLE_TIME + 1e-12
    t = trace.time[window]
    torque = trace.torque[window]
    reference = np.array([command(tk - controller.dt)[1] for tk in t])
    basis = np.exp(-2j * math.pi * np.outer(freqs, t))
    response = (basis @ torque) / (basis @ reference)
    return FrequencyResponse(
        pivot=pivot,
        stiffness=stiffness,
        frequency=freqs,
        gain=np.abs(response),
        phase_deg=np.degrees(np.unwrap(np.angle(response))),
        amplitude=amplitude,
    )


def _motor_torque(motor: Any, speed: np.ndarray) -> np.ndarray:
    """Continuous shaft torque [N·m] a motor's driver allows at ``speed`` [rad/s] (>= 0)."""
    current = np.full_like(speed, motor.continuous_current)
    voltage = getattr(motor, "supply_voltage", math.inf)
    resistance = getattr(motor, "resistance", None)
    if math.isfinite(voltage) and resistance:
        back_emf = (voltage - motor.torque_constant * speed) / resistance
        current = np.clip(np.minimum(current, back_emf), 0.0, None)
    return motor.torque_constant * current


@dataclass(frozen=True)
class TorqueSpeedEnvelope:
    """The output torque-speed envelope at constant stiffness (module docstring).

    Attributes:
        speed: (M,) output speed [rad/s], 0 to the speed limit.
        torque: (M,) largest continuous output torque [N·m] at each speed.
        speed_limit: The controller's output speed limit [rad/s] (motor max speeds).
        voltage_limited: Whether a motor's back-EMF limit enters (its params carry a finite
            supply voltage).
    """

    speed: np.ndarray
    torque: np.ndarray
    speed_limit: float
    voltage_limited: bool


def torque_speed_envelope(
    params: DSOVSAParams | None = None, dynamics: DynamicsParams | None = None, points: int = 200
) -> TorqueSpeedEnvelope:
    """Return the output torque-speed envelope of one DSO-VSA (module docstring)."""
    p = params or DSOVSAParams()
    dyn = dynamics or DynamicsParams()
    m1, m2 = dyn.motor_1, dyn.motor_2
    n1, n2 = abs(p.ratio_ring), abs(p.ratio_sun)
    limit = min(m1.max_speed / n1, m2.max_speed / n2)
    speed = np.linspace(0.0, limit, points)
    ring = n1 * _motor_torque(m1, n1 * speed) / p.alpha
    sun = n2 * _motor_torque(m2, n2 * speed) / (1.0 - p.alpha)
    voltage = any(math.isfinite(getattr(m, "supply_voltage", math.inf)) for m in (m1, m2))
    return TorqueSpeedEnvelope(speed, np.minimum(ring, sun), limit, voltage)
