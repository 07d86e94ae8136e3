"""The paper's five experiments (reference section 6) plus the nominal ratings, in simulation.

Each function returns ``(metrics, series)``: ``metrics`` in the units its keys name (the
``metrics.json`` sub-dictionary), ``series`` the arrays its plot needs (SI). Times: the paper's
90 % rise time, from the step to the first crossing of 90 % of the step; the fall time likewise
to the first crossing of 10 %. The output is held fixed (the paper's F/T sensor) unless stated.
"""

from __future__ import annotations

import math
from functools import partial
from typing import Any

import numpy as np

from exo_vsa.actuator import coupled, laws, vsm
from exo_vsa.actuator.controller import TRACKING_GAINS, CascadeGains, CascadePI
from exo_vsa.actuator.coupled import CoupledCascadePI, CoupledVSA, HVSAParams
from exo_vsa.actuator.dynamics import DSOVSA, DynamicsParams, series_stiffness
from exo_vsa.actuator.params import DSOVSAParams
from exo_vsa.experiments.harness import Trace, run
from exo_vsa.units import rad_per_s_to_rpm, to_mm, to_nm_per_deg

Result = tuple[dict[str, Any], dict[str, Any]]


def _pivot_angle(params: DSOVSAParams, pivot: float) -> float:
    return math.acos(1.0 - pivot / params.internal_gear_radius)


def _at(params: DSOVSAParams, pivot: float, cls: type[DSOVSA] = DSOVSA) -> DSOVSA:
    """An actuator at rest with its pivot at ``pivot`` [m] (its class's default dynamics)."""
    return cls(params, state=[0.0, _pivot_angle(params, pivot), 0.0, 0.0])


def crossing_time(time: np.ndarray, signal: np.ndarray, start: float, level: float) -> float:
    """First time [s] after ``start`` where ``signal`` crosses ``level`` from its value at
    ``start``, minus ``start`` (NaN if it never does)."""
    after = time >= start
    first = signal[after][0]
    hit = (signal >= level) if level > first else (signal <= level)
    index = np.flatnonzero(after & hit)
    return float(time[index[0]] - start) if index.size else math.nan


def _sine_command(
    stiffness: float, amplitude: float, frequency: float, t: float
) -> tuple[float, float, float]:
    return stiffness, amplitude * math.sin(2.0 * math.pi * frequency * t), 0.0


def _pulse_command(
    stiffness: float, amplitude: float, on: float, off: float, t: float
) -> tuple[float, float, float]:
    return stiffness, amplitude if on <= t < off else 0.0, 0.0


def _constant_command(stiffness: float, t: float) -> tuple[float, float, float]:
    return stiffness, 0.0, 0.0


def _triangle(amplitude: float, period: float):
    """Output sweep 0 -> +A -> -A -> 0 over ``period`` [s]: (q_out [rad], v_out [rad/s])."""
    slope = 4.0 * amplitude / period

    def output(t: float) -> tuple[float, float]:
        phase = (t % period) / period
        if phase < 0.25:
            return slope * phase * period, slope
        if phase < 0.75:
            return amplitude - slope * (phase - 0.25) * period, -slope
        return -amplitude + slope * (phase - 0.75) * period, slope

    return output


def calibration(params: DSOVSAParams | None = None, sweep_time: float = 1.0) -> Result:
    """Stiffness calibration: pivot 0..50 mm in 5 mm steps; at each, the internal gear held by
    the controller (impedance mode, q_eq = 0) while the output sweeps to 80 % of the deflection
    envelope and back; the torque-deflection slope is fitted and compared with the stiffness law.

    Also gives the ``stiffness_law`` metrics (the fits at 30 and 45 mm).
    """
    p = params or DSOVSAParams()
    dyn = DynamicsParams()
    pivots = [0.005 * k for k in range(11)]
    fitted, model, loops = [], [], []
    for pivot in pivots:
        actuator = _at(p, pivot)
        controller = CascadePI(p, dyn)
        stiffness = series_stiffness(p, dyn, pivot)
        amplitude = 0.8 * float(vsm.max_deflection(p, pivot))
        settle = 0.2
        sweep = _triangle(amplitude, sweep_time)

        def output(t: float, sweep=sweep, settle=settle) -> tuple[float, float]:
            return (0.0, 0.0) if t < settle else sweep(t - settle)

        trace = run(
            actuator,
            controller,
            partial(_constant_command, stiffness),
            settle + sweep_time,
            output,
            impedance=True,
        )
        mask = trace.time > settle
        x, y = trace.deflection[mask], trace.torque[mask]
        slope = float(np.polyfit(x, y, 1)[0])
        fitted.append(-slope)
        model.append(float(vsm.stiffness(p, pivot)))
        loops.append((x, y))
    fitted_deg = [to_nm_per_deg(v) for v in fitted]
    model_deg = [to_nm_per_deg(v) for v in model]
    errors = [abs(f - m) / m for f, m in zip(fitted, model, strict=True) if m > 0.0]
    metrics = {
        "pivot_mm": [round(to_mm(v), 6) for v in pivots],
        "fitted_Nm_per_deg": fitted_deg,
        "model_Nm_per_deg": model_deg,
        "max_rel_error": max(errors),
    }
    law = {
        "at_30mm_Nm_per_deg": fitted_deg[6],
        "at_45mm_Nm_per_deg": fitted_deg[9],
    }
    series = {"pivots": np.array(pivots), "fitted": np.array(fitted), "loops": loops}
    return {"calibration": metrics, "stiffness_law": law}, series


def stiffness_regulation(
    params: DSOVSAParams | None = None, duration: float = 5.0, gains: CascadeGains | None = None
) -> Result:
    """Zero torque demand, output held: l_s = 30 + 30 sin(pi t) mm (0.5 Hz; the peaks are the
    rigid mode) -> RMS pivot error over t >= 1 s; and a 0 -> 60 mm step at t = 0.1 s (the end
    is the rigid mode) -> 90 % rise time and the stroke time (to l_t - 0.05 mm). ``gains``:
    the cascade's, default :data:`~exo_vsa.actuator.controller.TRACKING_GAINS` (the pivot's
    reference-rate feed-forward on: the protocol is a trajectory)."""
    p = params or DSOVSAParams()
    dyn = DynamicsParams()
    gains = gains or TRACKING_GAINS
    half = 0.5 * p.stroke

    def target(t: float) -> float:
        return half + half * math.sin(math.pi * t)

    def command(t: float) -> tuple[float, float, float]:
        lever = min(max(target(t), 0.0), p.stroke)
        return series_stiffness(p, dyn, lever), 0.0, 0.0

    sine = run(_at(p, half), CascadePI(p, dyn, gains), command, duration)
    reference = np.array([target(t - 1e-3) for t in sine.time])
    mask = sine.time >= 1.0
    rms = float(np.sqrt(np.mean((sine.pivot[mask] - reference[mask]) ** 2)))
    step, start = _stroke_step(p, dyn, gains)
    rise = crossing_time(step.time, step.pivot, start, 0.9 * p.stroke)
    stroke = crossing_time(step.time, step.pivot, start, p.stroke - 5e-5)
    metrics = {"sine_rms_error_mm": to_mm(rms), "step_rise_time_s": rise}
    series = {"sine": sine, "reference": reference, "step": step, "stroke_time_s": stroke}
    return {"stiffness_regulation": metrics}, series


def _stroke_step(
    p: DSOVSAParams, dyn: DynamicsParams, gains: CascadeGains | None = None
) -> tuple[Any, float]:
    """A 0 -> 60 mm pivot step at t = 0.1 s (its end is the rigid mode), output held."""
    start = 0.1
    step = run(
        _at(p, 0.0),
        CascadePI(p, dyn, gains),
        lambda t: (math.inf if t >= start else 0.0, 0.0, 0.0),
        1.5,
    )
    return step, start


def stiffness_variation_time(params: DSOVSAParams | None = None) -> float:
    """Simulated stiffness variation time [s]: the 90 % rise time of the 0 -> 60 mm pivot step
    under the cascade PI (the paper's 0.82 s, Table I)."""
    p = params or DSOVSAParams()
    step, start = _stroke_step(p, DynamicsParams())
    return crossing_time(step.time, step.pivot, start, 0.9 * p.stroke)


def torque_control(params: DSOVSAParams | None = None, duration: float = 4.0) -> Result:
    """Output held, at l_s = 30 and 45 mm: a 7 N·m sine at 0.5 Hz (RMS error over t >= 1 s)
    and a 7 N·m step on at 0.2 s, off at 1.2 s (rise and fall times)."""
    p = params or DSOVSAParams()
    dyn = DynamicsParams()
    metrics: dict[str, Any] = {}
    series: dict[str, Any] = {}
    on, off = 0.2, 1.2
    for name, pivot in (("low", 0.030), ("high", 0.045)):
        stiffness = series_stiffness(p, dyn, pivot)
        sine = run(
            _at(p, pivot),
            CascadePI(p, dyn),
            partial(_sine_command, stiffness, 7.0, 0.5),
            duration,
        )
        reference = 7.0 * np.sin(math.pi * (sine.time - 1e-3))
        mask = sine.time >= 1.0
        rms = float(np.sqrt(np.mean((sine.torque[mask] - reference[mask]) ** 2)))
        step = run(
            _at(p, pivot),
            CascadePI(p, dyn),
            partial(_pulse_command, stiffness, 7.0, on, off),
            2.2,
        )
        metrics[name] = {
            "pivot_mm": round(to_mm(pivot)),
            "sine_rms_error_Nm": rms,
            "step_rise_time_s": crossing_time(step.time, step.torque, on, 0.9 * 7.0),
            "step_fall_time_s": crossing_time(step.time, step.torque, off, 0.1 * 7.0),
        }
        series[name] = {"sine": sine, "reference": reference, "step": step}
    return {"torque_control": metrics}, series


def decoupling(params: DSOVSAParams | None = None, duration: float = 3.0) -> Result:
    """Constant stiffness, output held, 7 N·m sine at 1 Hz: the DSO-VSA (l_s = 40 mm,
    1.28 N·m/deg: 7 N·m is half its envelope) against the coupled baseline, the paper's HVSA
    (:mod:`exo_vsa.actuator.coupled`), commanded the same stiffness (inside its 0.070-2.200
    N·m/deg; 7 N·m is inside its 8.5 N·m, so the torque is not scaled) under the same cascade.
    Its stiffness falls with the deflection (``k0 cos 2 phi``), so its controller must move
    the pivot to hold it. Pivot standard deviation and torque RMS error over t >= 1 s."""
    p = params or DSOVSAParams()
    dyn = DynamicsParams()
    stiffness = series_stiffness(p, dyn, 0.040)
    hvsa = HVSAParams()
    hvsa_pivot = float(laws.pivot_for_stiffness(coupled.record(hvsa), stiffness))
    metrics: dict[str, Any] = {}
    series: dict[str, Any] = {}
    for name, plant, control in (
        ("dso_vsa", _at(p, 0.040), CascadePI(p, dyn)),
        ("coupled", _at(hvsa, hvsa_pivot, CoupledVSA), CoupledCascadePI(hvsa)),
    ):
        trace = run(
            plant,
            control,
            lambda t: (stiffness, 7.0 * math.sin(2.0 * math.pi * t), 0.0),
            duration,
        )
        reference = 7.0 * np.sin(2.0 * math.pi * (trace.time - 1e-3))
        mask = trace.time >= 1.0
        metrics[name] = {
            "pivot_std_mm": to_mm(float(np.std(trace.pivot[mask]))),
            "torque_rms_error_Nm": float(
                np.sqrt(np.mean((trace.torque[mask] - reference[mask]) ** 2))
            ),
        }
        series[name] = {"trace": trace, "reference": reference}
    return {"decoupling": metrics}, series


def load_sharing(params: DSOVSAParams | None = None, duration: float = 4.0) -> Result:
    """Constant stiffness (l_s = 40 mm), internal gear held (impedance, q_eq = 0), output turned
    slowly through 80 % of the deflection range and back: ratio of the least-squares slopes of
    the ring-gear and sun-gear drive torques against the torque on the link (expected 2:1,
    R:r)."""
    p = params or DSOVSAParams()
    dyn = DynamicsParams()
    pivot = 0.040
    amplitude = 0.8 * float(vsm.max_deflection(p, pivot))
    trace = run(
        _at(p, pivot),
        CascadePI(p, dyn),
        lambda t: (series_stiffness(p, dyn, pivot), 0.0, 0.0),
        duration,
        _triangle(amplitude, duration),
        impedance=True,
    )
    # regress each gear torque on the link torque (both are noisy from the encoders, so a
    # regression of one on the other would be biased low: errors in variables)
    link = trace.torque
    ring_slope = float(np.dot(trace.ring_torque, link) / np.dot(link, link))
    sun_slope = float(np.dot(trace.sun_torque, link) / np.dot(link, link))
    ratio = ring_slope / sun_slope
    return {"load_sharing": {"ring_to_sun_torque_ratio": ratio}}, {"trace": trace}


def nominal(params: DSOVSAParams | None = None) -> Result:
    """The two separate operating points of Table I (reference section 5).

    Torque: rigid mode, output held, the internal gear commanded 0.05 rad past the output so the
    motors saturate at their continuous currents; mean link torque over the last 0.3 s.
    Speed: constant stiffness (30 mm), unloaded output, equilibrium ramped at 10 rad/s so the
    motor speed limits bind; mean output rate over the last 0.5 s.
    """
    p = params or DSOVSAParams()
    dyn = DynamicsParams()
    torque_trace = run(
        _at(p, p.stroke),
        CascadePI(p, dyn),
        lambda t: (math.inf, 0.0, 0.05),
        1.0,
        impedance=True,
    )
    torque = float(np.mean(torque_trace.torque[torque_trace.time > 0.7]))
    stiffness = series_stiffness(p, dyn, 0.030)
    speed_trace = run(
        _at(p, 0.030),
        CascadePI(p, dyn),
        lambda t: (stiffness, 0.0, 10.0 * t),
        1.5,
        impedance=True,
        free_output=True,
    )
    speed = float(np.mean(speed_trace.rate_pos[speed_trace.time > 1.0]))
    metrics = {"torque_Nm": abs(torque), "speed_rpm": rad_per_s_to_rpm(abs(speed))}
    return {"nominal": metrics}, {"torque": torque_trace, "speed": speed_trace}


__all__ = [
    "Trace",
    "calibration",
    "crossing_time",
    "decoupling",
    "load_sharing",
    "nominal",
    "stiffness_regulation",
    "torque_control",
]
