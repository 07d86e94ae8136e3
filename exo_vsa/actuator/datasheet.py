"""The DSO-VSA datasheet: the static columns of the paper's Table II computed from parameters."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from exo_vsa.actuator import vsm
from exo_vsa.actuator.params import DSOVSAParams
from exo_vsa.units import rad_per_s_to_rpm, to_mm, to_nm_per_deg


def datasheet(params: DSOVSAParams | None = None) -> dict[str, Any]:
    """Static characteristics of one DSO-VSA, in SI and in the paper's units (labelled keys).

    Keys ending in ``_Nm_per_rad``, ``_m``, ``_rad``, ``_Nm``, ``_J``, ``_rad_per_s`` are SI;
    ``_Nm_per_deg``, ``_mm``, ``_deg``, ``_rpm`` are the paper's units. The unbounded stiffness
    of the rigid end is ``inf`` here and ``null`` once written as JSON
    (:func:`exo_vsa.units.jsonable`).

    The nominal torque is the parameter that caps the envelope (motors' continuous torque through
    the gears); ``envelope_nominal_pivot_m`` is where the spring envelope reaches it.
    """
    p = params or DSOVSAParams()
    crossover = vsm.crossover_pivot(p)
    # The spring envelope r_tau k_s h (l_s / (l_t - l_s)) reaches the nominal torque at:
    gain = p.output_radius * p.spring_constant * p.spring_max_compression
    nominal_pivot = p.stroke * p.nominal_torque / (p.nominal_torque + gain)
    energy = 0.5 * p.spring_constant * p.spring_max_compression**2
    stiff_min, stiff_max = 0.0, math.inf
    return {
        "stiffness_min_Nm_per_rad": stiff_min,
        "stiffness_max_Nm_per_rad": stiff_max,
        "stiffness_min_Nm_per_deg": to_nm_per_deg(stiff_min),
        "stiffness_max_Nm_per_deg": to_nm_per_deg(stiff_max),
        "stiffness_at_30mm_Nm_per_deg": to_nm_per_deg(float(vsm.stiffness(p, 0.030))),
        "stiffness_at_45mm_Nm_per_deg": to_nm_per_deg(float(vsm.stiffness(p, 0.045))),
        "deflection_range_rad": p.max_deflection_mech,
        "deflection_range_deg": math.degrees(p.max_deflection_mech),
        "nominal_torque_Nm": p.nominal_torque,
        "nominal_speed_rad_per_s": p.nominal_speed,
        "nominal_speed_rpm": rad_per_s_to_rpm(p.nominal_speed),
        "max_elastic_energy_J": energy,
        "crossover_pivot_m": crossover,
        "crossover_pivot_mm": to_mm(crossover),
        "envelope_nominal_pivot_m": nominal_pivot,
        "envelope_nominal_pivot_mm": to_mm(nominal_pivot),
        "stroke_m": p.stroke,
        "stroke_mm": to_mm(p.stroke),
        "decoupled": True,
    }


def plot_curves(params: DSOVSAParams | None, directory: Path) -> list[Path]:
    """Write the paper's Fig. 3 curves (stiffness and max deflection vs pivot) as PNG files.

    Returns:
        The paths written.
    """
    from exo_vsa.plotting import pyplot, save

    plt = pyplot()
    p = params or DSOVSAParams()
    directory.mkdir(parents=True, exist_ok=True)
    pivot = np.linspace(0.0, 0.055, 400)  # [m] the stiffness grows without bound near l_t
    stiffness = np.asarray(vsm.stiffness(p, pivot))
    deflection = np.asarray(vsm.max_deflection(p, pivot))
    torque = np.asarray(vsm.max_torque(p, pivot))
    written = []

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(pivot * 1e3, stiffness * math.pi / 180.0)
    ax.set_yscale("log")
    ax.set_xlabel("pivot position l_s [mm]")
    ax.set_ylabel("stiffness [N·m/deg]")
    ax.set_title("DSO-VSA stiffness vs pivot (paper Fig. 3)")
    ax.grid(True, which="both", alpha=0.3)
    written.append(save(fig, directory / "stiffness_vs_pivot.png", dpi=120))

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(pivot * 1e3, np.degrees(deflection), label="max deflection")
    ax.axvline(vsm.crossover_pivot(p) * 1e3, color="gray", ls="--", label="crossover")
    ax.set_xlabel("pivot position l_s [mm]")
    ax.set_ylabel("max deflection [deg]")
    ax2 = ax.twinx()
    ax2.plot(pivot * 1e3, torque, color="C1", label="max torque")
    ax2.set_ylabel("max torque [N·m]")
    ax.set_title("DSO-VSA deflection and torque envelope vs pivot")
    ax.legend(loc="lower left")
    ax2.legend(loc="upper left")
    ax.grid(True, alpha=0.3)
    written.append(save(fig, directory / "max_deflection_vs_pivot.png", dpi=120))
    return written
