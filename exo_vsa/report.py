"""Plots of a simulation run (matplotlib, PNG files): what a researcher looks at first.

Everything is converted at this edge: angles in degrees, pivots in mm, stiffness in N·m/rad
(labelled on every axis).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from exo_vsa.plotting import pyplot, save


def _figure(rows: int, title: str) -> tuple[Any, Any]:
    fig, axes = pyplot().subplots(
        rows, 1, figsize=(9, 2.2 * rows + 0.8), sharex=True, squeeze=False
    )
    fig.suptitle(title)
    return fig, axes[:, 0]


def plot_run(log: Any, directory: str | Path, exo: Any | None = None) -> list[Path]:
    """Write the run's plots into ``directory``; returns the paths.

    ``joints.png`` (angles vs reference and equilibrium), ``stiffness.png`` (stiffness and
    pivot), ``torques.png`` (spring, feed-forward and patient torques), ``interaction.png``,
    ``allocator.png`` (solve time and status), ``hand.png`` (hand path vs reference),
    ``cuffs.png`` (cuff forces against the body-region limits, :func:`plot_cuffs`; runs with
    cuffs only).
    """
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    t, names = log.t, log.joint_names
    n = len(names)
    q_idx = list(exo.q_indices) if exo is not None else list(range(n))
    q = log.q[:, q_idx]
    written = []

    fig, axes = _figure(n, f"{log.task}: joint angles")
    for i, ax in enumerate(axes):
        ax.plot(t, np.degrees(q[:, i]), label="q")
        if np.isfinite(log.q_ref[:, i]).any():
            ax.plot(t, np.degrees(log.q_ref[:, i]), "--", label="reference")
        ax.plot(t, np.degrees(log.q_eq[:, i]), ":", label="equilibrium q_eq")
        ax.set_ylabel(f"{names[i]}\n[deg]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    written.append(save(fig, out / "joints.png"))

    fig, axes = _figure(2, f"{log.task}: stiffness and pivot")
    for i in range(n):
        axes[0].semilogy(t, log.stiffness[:, i], label=names[i])
        axes[1].plot(t, log.pivot[:, i] * 1e3, label=names[i])
    axes[0].set_ylabel("allocated stiffness\n[N·m/rad]")
    axes[1].set_ylabel("pivot position\n[mm]")
    axes[0].legend(fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    axes[-1].set_xlabel("time [s]")
    written.append(save(fig, out / "stiffness.png"))

    fig, axes = _figure(n, f"{log.task}: torques on the links")
    for i, ax in enumerate(axes):
        ax.plot(t, log.spring_torque[:, i], label="actuator (spring)")
        ax.plot(t, log.torque_ff[:, i], "--", label="feed-forward command")
        ax.plot(t, log.patient_torque[:, i], ":", label="patient")
        ax.set_ylabel(f"{names[i]}\n[N·m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    written.append(save(fig, out / "torques.png"))

    fig, axes = _figure(1, f"{log.task}: interaction torque (exoskeleton on the arm)")
    for i in range(n):
        axes[0].plot(t, log.interaction_torque[:, i], label=names[i])
    axes[0].set_ylabel("interaction torque [N·m]")
    axes[0].set_xlabel("time [s]")
    axes[0].legend(fontsize=8)
    axes[0].grid(alpha=0.3)
    written.append(save(fig, out / "interaction.png"))

    fig, axes = _figure(2, f"{log.task}: allocator")
    solved = np.isfinite(log.allocator_time)
    axes[0].plot(t[solved], log.allocator_time[solved] * 1e6, ".", ms=2)
    axes[0].set_ylabel("solve time [us]")
    axes[1].plot(t, log.tick_time * 1e6, lw=0.5)
    axes[1].set_ylabel("tick wall time [us]")
    failed = log.allocator_status == 0
    if failed.any():
        axes[0].plot(t[failed], np.zeros(failed.sum()), "rx", label="safe command")
        axes[0].legend(fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    written.append(save(fig, out / "allocator.png"))

    fig, axes = _figure(3, f"{log.task}: hand position")
    for k, label in enumerate("xyz"):
        axes[k].plot(t, log.hand_position[:, k], label="hand")
        if np.isfinite(log.hand_ref[:, k]).any():
            axes[k].plot(t, log.hand_ref[:, k], "--", label="reference")
        axes[k].set_ylabel(f"{label} [m]")
        axes[k].grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("time [s]")
    written.append(save(fig, out / "hand.png"))
    written.extend(plot_cuffs(log, out))
    return written


def plot_cuffs(log: Any, directory: str | Path) -> list[Path]:
    """``cuffs.png``: each cuff's force magnitude on the skin against the body-region limits
    (the default :class:`~exo_vsa.sim.cuffs.CuffLimits`, ISO/TS 15066), and its moment; nothing
    for a run without cuffs (the arm welded)."""
    from exo_vsa.sim.cuffs import CuffLimits

    force = log.arrays.get("cuff_force")
    if force is None or not np.isfinite(force).any():
        return []
    moment = log.arrays["cuff_moment"]
    limits = CuffLimits()
    quasi, transient = dict(limits.quasi_static), dict(limits.transient)
    fig, axes = _figure(2, f"{log.task}: cuff forces on the arm")
    for c, name in enumerate(("upper_arm", "forearm")):
        line = axes[0].plot(log.t, np.linalg.norm(force[:, c], axis=1), label=name)[0]
        colour = line.get_color()
        axes[0].axhline(quasi[name], color=colour, ls="--", lw=0.8, label=f"{name} quasi-static")
        axes[0].axhline(transient[name], color=colour, ls=":", lw=0.8, label=f"{name} transient")
        axes[1].plot(log.t, np.linalg.norm(moment[:, c], axis=1), label=name)
    peak = float(np.nanmax(np.linalg.norm(force, axis=2)))
    # the quasi-static limits always in view, the transient ones when the force comes near
    axes[0].set_ylim(0.0, max(1.2 * peak, 1.1 * max(quasi.values())))
    axes[0].set_ylabel("|force| [N]\n(limits: ISO/TS 15066)")
    axes[1].set_ylabel("|moment| [N·m]")
    axes[0].legend(fontsize=7, ncol=3)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    return [save(fig, Path(directory) / "cuffs.png")]
