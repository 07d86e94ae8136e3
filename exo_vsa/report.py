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
    ``stiffness_ellipses.png`` (target and achieved hand stiffness, :func:`plot_stiffness_ellipses`;
    only for runs with a Cartesian target).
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
    ellipses = plot_stiffness_ellipses(log, out / "stiffness_ellipses.png")
    if ellipses is not None:
        written.append(ellipses)
    return written


#: Planes the ellipses are drawn in: (name, axis indices) of the world frame.
_PLANES = (("x-y (top view)", (0, 1)), ("x-z (side view)", (0, 2)))


def _ellipse(stiffness: np.ndarray, plane: tuple[int, int]) -> np.ndarray:
    """Points (2, 100) of the stiffness ellipse of ``stiffness`` [N/m] in ``plane``: the
    in-plane block's principal stiffnesses as semi-axes [N/m] along its principal axes."""
    block = stiffness[np.ix_(plane, plane)]
    eigenvalues, axes = np.linalg.eigh(0.5 * (block + block.T))
    angle = np.linspace(0.0, 2.0 * np.pi, 100)
    circle = np.stack([np.cos(angle), np.sin(angle)])
    return (axes * np.maximum(eigenvalues, 0.0)) @ circle  # type: ignore[no-any-return]


def plot_stiffness_ellipses(log: Any, path: str | Path, moments: int = 4) -> Path | None:
    """Target (dashed) and achieved (solid: springs plus any active part) hand stiffness
    ellipses at ``moments`` evenly spaced solves, in the top and side views; semi-axes are the
    in-plane principal stiffnesses [N/m], the title gives each moment's median per-axis miss
    as a factor. None (nothing written) if the run had no Cartesian target."""
    asked_all = getattr(log, "target_stiffness", None)
    if asked_all is None:
        return None
    from exo_vsa.allocation.miss import axis_misses

    solved = np.flatnonzero(
        (log.allocator_status == 1.0)
        & np.isfinite(asked_all).all(axis=(1, 2))
        & (np.abs(asked_all).max(axis=(1, 2)) > 0.0)
    )
    if solved.size == 0:
        return None
    picks = solved[np.linspace(0, solved.size - 1, moments).round().astype(int)]
    fig, axes = pyplot().subplots(
        len(_PLANES), len(picks), figsize=(3.2 * len(picks), 6.4), squeeze=False
    )
    fig.suptitle(f"{log.task}: hand stiffness, target (dashed) and achieved (solid) [N/m]")
    for column, k in enumerate(picks.tolist()):
        asked = asked_all[k]
        achieved = log.cartesian_stiffness[k] + np.nan_to_num(log.active_stiffness[k])
        miss = axis_misses(asked, achieved)
        for row, (name, plane) in enumerate(_PLANES):
            ax = axes[row, column]
            target_points, achieved_points = _ellipse(asked, plane), _ellipse(achieved, plane)
            ax.plot(*target_points, "k--", label="target")
            ax.plot(*achieved_points, "C0-", label="achieved")
            limit = 1.05 * max(np.abs(target_points).max(), np.abs(achieved_points).max())
            ax.set_xlim(-limit, limit)
            ax.set_ylim(-limit, limit)
            ax.set_aspect("equal")
            ax.grid(alpha=0.3)
            ax.set_xlabel(f"{name} [N/m]", fontsize=8)
            ax.tick_params(labelsize=7)
            if row == 0:
                factor = float(np.exp(np.median(miss))) if miss.size else 1.0
                ax.set_title(f"t = {log.t[k]:.2f} s, miss x{factor:.2f}", fontsize=9)
    axes[0, 0].legend(fontsize=7)
    return save(fig, Path(path))
