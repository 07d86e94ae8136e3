"""Figures of the re-run experiments: model (the paper's law or the command) vs simulated.

Edges only: lengths in mm, stiffness in N·m/deg, angles in deg, as the axis labels say.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from exo_vsa.actuator import vsm
from exo_vsa.actuator.params import DSOVSAParams
from exo_vsa.plotting import pyplot, save


def stiffness_law(series: dict[str, Any], directory: Path) -> Path:
    """Stiffness vs pivot: the law (model) and the simulated calibration fits."""
    plt = pyplot()
    p = DSOVSAParams()
    pivot = np.linspace(0.0, 0.052, 300)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(pivot * 1e3, np.asarray(vsm.stiffness(p, pivot)) * math.pi / 180, label="model (law)")
    ax.plot(series["pivots"] * 1e3, series["fitted"] * math.pi / 180, "o", label="simulated (fit)")
    ax.set_yscale("symlog", linthresh=1e-3)
    ax.set_xlabel("pivot position l_s [mm]")
    ax.set_ylabel("stiffness [N·m/deg]")
    ax.set_title("Stiffness law")
    ax.legend()
    ax.grid(True, alpha=0.3)
    return save(fig, directory / "stiffness_law.png")


def calibration(series: dict[str, Any], directory: Path) -> Path:
    """Torque-deflection loops at each pivot with the model's line, in the API's sign: the
    spring torque on the link, ``-stiffness * theta_tau`` (the paper plots its negative)."""
    plt = pyplot()
    p = DSOVSAParams()
    fig, ax = plt.subplots(figsize=(6, 4))
    for index, (pivot, (x, y)) in enumerate(zip(series["pivots"], series["loops"], strict=True)):
        if index % 2:
            continue
        color = f"C{index // 2}"
        ax.plot(
            np.degrees(x), y, color=color, lw=4, alpha=0.5, label=f"simulated {pivot * 1e3:.0f} mm"
        )
        line = np.linspace(x.min(), x.max(), 2)
        ax.plot(np.degrees(line), -float(vsm.stiffness(p, pivot)) * line, "k--", lw=1)
    ax.set_xlabel("deflection theta_tau = theta_o - theta_pos [deg]")
    ax.set_ylabel("spring torque on the link [N·m]")
    ax.set_title("Stiffness calibration (black dashed: model law, -k theta_tau)", fontsize=10)
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    return save(fig, directory / "calibration.png")


def stiffness_regulation(series: dict[str, Any], directory: Path) -> Path:
    """Pivot sine and step: command (model) vs simulated."""
    plt = pyplot()
    sine, step = series["sine"], series["step"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    axes[0].plot(sine.time, series["reference"] * 1e3, "--", label="commanded")
    axes[0].plot(sine.time, sine.pivot * 1e3, label="simulated")
    axes[0].set_title("0.5 Hz pivot sine, zero torque")
    axes[1].plot(step.time, np.where(step.time >= 0.1, 60.0, 0.0), "--", label="commanded")
    axes[1].plot(step.time, step.pivot * 1e3, label="simulated")
    axes[1].set_title(f"0 -> 60 mm step (stroke {series['stroke_time_s']:.3f} s)")
    for ax in axes:
        ax.set_xlabel("time [s]")
        ax.set_ylabel("pivot position l_s [mm]")
        ax.legend()
        ax.grid(True, alpha=0.3)
    return save(fig, directory / "stiffness_regulation.png")


def torque_control(series: dict[str, Any], directory: Path) -> Path:
    """Torque sine and step at 30 and 45 mm: command vs simulated."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(10, 7))
    for row, name in enumerate(("low", "high")):
        data = series[name]
        sine, step = data["sine"], data["step"]
        label = "30 mm" if name == "low" else "45 mm"
        axes[row, 0].plot(sine.time, data["reference"], "--", label="commanded")
        axes[row, 0].plot(sine.time, sine.torque, label="simulated")
        axes[row, 0].set_title(f"7 N·m sine 0.5 Hz, {label}")
        command = np.where((step.time >= 0.2) & (step.time < 1.2), 7.0, 0.0)
        axes[row, 1].plot(step.time, command, "--", label="commanded")
        axes[row, 1].plot(step.time, step.torque, label="simulated")
        axes[row, 1].set_title(f"7 N·m step, {label}")
    for ax in axes.ravel():
        ax.set_xlabel("time [s]")
        ax.set_ylabel("torque on link [N·m]")
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
    return save(fig, directory / "torque_control.png")


def decoupling(series: dict[str, Any], directory: Path) -> Path:
    """Pivot motion and torque of the DSO-VSA and the HVSA (coupled baseline) under a 1 Hz
    torque sine at the same constant stiffness."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for name, label in (("dso_vsa", "DSO-VSA"), ("coupled", "HVSA (coupled)")):
        trace = series[name]["trace"]
        motion = (trace.pivot - trace.pivot[0]) * 1e3
        axes[0].plot(trace.time, motion, label=f"{label} (simulated)")
        axes[1].plot(trace.time, trace.torque, label=f"{label} (simulated)")
    reference = series["dso_vsa"]["reference"]
    axes[1].plot(series["dso_vsa"]["trace"].time, reference, "k--", label="commanded")
    axes[0].set_ylabel("pivot motion l_s - l_s(0) [mm]")
    axes[1].set_ylabel("torque on link [N·m]")
    axes[0].set_title("Pivot at constant stiffness (1.28 N·m/deg)")
    axes[1].set_title("7 N·m sine at 1 Hz")
    for ax in axes:
        ax.set_xlabel("time [s]")
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
    return save(fig, directory / "decoupling.png")


def load_sharing(series: dict[str, Any], directory: Path) -> Path:
    """Ring and sun drive torques against the spring torque, with the model's 2/3 and 1/3."""
    plt = pyplot()
    trace = series["trace"]
    link = trace.torque
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(link, trace.ring_torque, ".", ms=2, label="ring (simulated)")
    ax.plot(link, trace.sun_torque, ".", ms=2, label="sun (simulated)")
    line = np.linspace(link.min(), link.max(), 2)
    ax.plot(line, 2.0 / 3.0 * line, "k--", label="model 2/3")
    ax.plot(line, 1.0 / 3.0 * line, "k:", label="model 1/3")
    ax.set_xlabel("torque on link [N·m]")
    ax.set_ylabel("gear drive torque [N·m]")
    ax.set_title("Dual-motor load sharing (40 mm)")
    ax.legend()
    ax.grid(True, alpha=0.3)
    return save(fig, directory / "load_sharing.png")


def nominal(series: dict[str, Any], directory: Path) -> Path:
    """Nominal torque (rigid, held) and nominal speed (unloaded) against Table I."""
    plt = pyplot()
    torque, speed = series["torque"], series["speed"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    axes[0].plot(torque.time, torque.torque, label="simulated")
    axes[0].axhline(55.7, ls="--", color="k", label="Table I 55.7 N·m")
    axes[0].set_ylabel("torque on link [N·m]")
    axes[0].set_title("Nominal torque (rigid mode, output held)")
    axes[1].plot(speed.time, speed.rate_pos * 60 / (2 * math.pi), label="simulated")
    axes[1].axhline(43.0, ls="--", color="k", label="Table I 43 rpm")
    axes[1].set_ylabel("output speed [rpm]")
    axes[1].set_title("Nominal speed (constant stiffness, unloaded)")
    peak = float(np.max(np.abs(torque.torque)))
    for ax in axes:
        ax.set_xlabel("time [s]")
        ax.legend()
        ax.grid(True, alpha=0.3)
    fig.text(
        0.01,
        0.01,
        f"The {peak:.0f} N·m peak in the first 0.1 s is not the rating: the motors, at their "
        "current limit from the start, accelerate their rotors (inertia reflected through\nthe "
        "gears) into the stiff rigid-mode spring, and a step of torque on a spring and an "
        "inertia overshoots to about twice its static value. The current limit holds\nthe "
        "mean at 55.7 N·m once the ringing has died out: the figure Table I rates.",
        fontsize=7.5,
    )
    return save(fig, directory / "nominal.png", caption_lines=3)
