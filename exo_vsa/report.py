"""Plots of a simulation run (matplotlib, PNG files): what a researcher looks at first.

Everything is converted at this edge: angles in degrees, pivots and hand positions in mm,
stiffness in N·m/rad or N/m (labelled on every axis). Signs follow the API: torques are on the
link. A figure drawn only when its data exist says so in :func:`plot_run`'s docstring; every
figure's caption (:data:`CAPTIONS`, shown under it in the run report) says what it shows.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from exo_vsa.plotting import (
    ENVELOPE_POINTS,
    draw_all,
    envelope,
    margins,
    prepare_frames,
    pyplot,
    save,
    subplots,
)

#: What each figure shows, by file name (the run report prints it under the picture).
CAPTIONS: dict[str, str] = {
    "joints.png": "Joint angles against the task's reference and the commanded equilibrium.",
    "stiffness.png": "Allocated joint stiffness (log scale) and the actuators' pivot positions.",
    "torques.png": "Torques on the links: the actuator springs, the feed-forward command and "
    "the patient's own torque.",
    "interaction.png": "Interaction torque, exoskeleton on the arm, per joint.",
    "allocator.png": "Impedance allocator: how often each solve status occurred, and the "
    "solve-time and tick-time distributions (median and 99th percentile marked).",
    "hand.png": "Hand position against the reference, per axis, over time.",
    "hand_path.png": "Hand path from above and from the side, relative to its start, with the "
    "reference path.",
    "aan_stiffness.png": "Assist-as-needed stiffness the task asked for (Emken 2007 rule) and "
    "the hand stiffness the allocator achieved along its principal axes.",
    "cuffs.png": "Force and moment at each cuff on the arm, against the body-region limits "
    "(ISO/TS 15066: quasi-static dashed, transient dotted).",
    "stiffness_ellipses.png": "Hand stiffness ellipses, target (dashed) and achieved (solid), "
    "from above and from the side at evenly spaced solves, with the median per-axis miss.",
    "torque_speed.png": "Output torque-speed envelope of one DSO-VSA at constant stiffness, "
    "with the nominal ratings and the run's operating points.",
    "torque_bode.png": "Torque loop frequency response (output held, small signal, simulated) "
    "at a low and a high stiffness.",
}
#: Body-region force limits [N] for the cuffs when the log carries none: ISO/TS 15066:2016
#: Table A.2, maximum permissible quasi-static contact force (upper arm and elbow 150 N, lower
#: arm and wrist 160 N, hand 140 N).
#: Haptic tunnel walls drawn at the offset where the tunnel pushes back with this force [N].
TUNNEL_WALL_FORCE = 10.0


def _column(rows: int) -> tuple[tuple[Any, ...], dict[str, Any]]:
    """:func:`~exo_vsa.plotting.subplots` arguments of a column of ``rows`` axes sharing time."""
    return (rows, 1), {"figsize": (9, 2.2 * rows + 0.8), "sharex": True, "squeeze": False}


#: :func:`~exo_vsa.plotting.subplots` arguments of the other run figures.
_ALLOCATOR = (1, 3), {"figsize": (11, 3.4), "gridspec_kw": {"width_ratios": [1, 1.6, 1.6]}}
_HAND_PATH = (1, 2), {"figsize": (10, 4.6)}
_AAN = (), {"figsize": (9, 3.6)}


def _ellipses(moments: int) -> tuple[tuple[Any, ...], dict[str, Any]]:
    return (len(_PLANES), moments), {"figsize": (3.2 * moments, 6.4), "squeeze": False}


def prepare_run_figures(joints: int) -> None:
    """Build the run figures' frames ahead of the data (:func:`~exo_vsa.plotting.
    prepare_frames`) for a model of ``joints`` actuated joints: what a worker does while the
    run is simulated (``exo-vsa demo``). A figure drawn later without a frame is drawn anyway."""
    prepare_frames(
        [
            _ellipses(ELLIPSE_MOMENTS),
            _column(joints),  # joints
            _column(2),  # stiffness
            _column(joints),  # torques
            _column(1),  # interaction
            _ALLOCATOR,
            _column(3),  # hand
            _HAND_PATH,
            _AAN,
            _column(2),  # cuffs
        ]
    )


def _figure(rows: int, title: str) -> tuple[Any, Any]:
    """A column of ``rows`` axes sharing time, laid out by fixed margins (cheap to draw)."""
    args, kwargs = _column(rows)
    fig, axes = subplots(*args, **kwargs)
    fig.suptitle(title)
    margins(fig, left=1.1, top=0.5, bottom=0.5, hspace=0.15)
    return fig, axes[:, 0]


def _line(ax: Any, t: np.ndarray, y: np.ndarray, *style: str, **kwargs: Any) -> Any:
    """``ax.plot`` of a time series by its envelope (:func:`exo_vsa.plotting.envelope`)."""
    return ax.plot(*envelope(t, y), *style, **kwargs)[0]


def plot_joints(log: Any, directory: Path, q_index: list[int]) -> Path:
    """``joints.png``: joint angles [deg] against the reference and the equilibrium."""
    t, names, q = log.t, log.joint_names, log.q[:, q_index]
    fig, axes = _figure(len(names), f"{log.task}: joint angles")
    for i, ax in enumerate(axes):
        _line(ax, t, np.degrees(q[:, i]), label="q")
        if np.isfinite(log.q_ref[:, i]).any():
            _line(ax, t, np.degrees(log.q_ref[:, i]), "--", label="reference")
        _line(ax, t, np.degrees(log.q_eq[:, i]), ":", label="equilibrium q_eq")
        ax.set_ylabel(f"{names[i]}\n[deg]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    return save(fig, directory / "joints.png", tight=False)


def plot_stiffness(log: Any, directory: Path) -> Path:
    """``stiffness.png``: allocated joint stiffness [N·m/rad] (log scale) and pivots [mm]."""
    t, names = log.t, log.joint_names
    fig, axes = _figure(2, f"{log.task}: stiffness and pivot")
    for i, name in enumerate(names):
        _line(axes[0], t, log.stiffness[:, i], label=name)
        _line(axes[1], t, log.pivot[:, i] * 1e3, label=name)
    axes[0].set_yscale("log")
    axes[0].set_ylabel("allocated stiffness\n[N·m/rad]")
    axes[1].set_ylabel("pivot position\n[mm]")
    axes[0].legend(fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    axes[-1].set_xlabel("time [s]")
    return save(fig, directory / "stiffness.png", tight=False)


def plot_torques(log: Any, directory: Path) -> Path:
    """``torques.png``: spring, feed-forward and patient torques on the links [N·m]."""
    t, names = log.t, log.joint_names
    fig, axes = _figure(len(names), f"{log.task}: torques on the links")
    for i, ax in enumerate(axes):
        _line(ax, t, log.spring_torque[:, i], label="actuator (spring)")
        _line(ax, t, log.torque_ff[:, i], "--", label="feed-forward command")
        _line(ax, t, log.patient_torque[:, i], ":", label="patient")
        ax.set_ylabel(f"{names[i]}\n[N·m]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    return save(fig, directory / "torques.png", tight=False)


def plot_interaction(log: Any, directory: Path) -> Path:
    """``interaction.png``: interaction torque, exoskeleton on the arm, per joint [N·m]."""
    fig, axes = _figure(1, f"{log.task}: interaction torque (exoskeleton on the arm)")
    for i, name in enumerate(log.joint_names):
        _line(axes[0], log.t, log.interaction_torque[:, i], label=name)
    axes[0].set_ylabel("interaction torque [N·m]")
    axes[0].set_xlabel("time [s]")
    axes[0].legend(fontsize=8)
    axes[0].grid(alpha=0.3)
    return save(fig, directory / "interaction.png", tight=False)


def plot_hand(log: Any, directory: Path) -> Path:
    """``hand.png``: hand position [m] against the reference, per axis, over time."""
    fig, axes = _figure(3, f"{log.task}: hand position")
    for k, label in enumerate("xyz"):
        _line(axes[k], log.t, log.hand_position[:, k], label="hand")
        if np.isfinite(log.hand_ref[:, k]).any():
            _line(axes[k], log.t, log.hand_ref[:, k], "--", label="reference")
        axes[k].set_ylabel(f"{label} [m]")
        axes[k].grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("time [s]")
    return save(fig, directory / "hand.png", tight=False)


def plot_run(
    log: Any,
    directory: str | Path,
    exo: Any | None = None,
    task: Any | None = None,
    workers: int = 1,
) -> list[Path]:
    """Write the run's plots into ``directory``; returns the paths.

    ``joints.png`` (angles vs reference and equilibrium), ``stiffness.png`` (stiffness and
    pivot), ``torques.png`` (spring, feed-forward and patient torques), ``interaction.png``,
    ``allocator.png`` (status counts, solve- and tick-time distributions), ``hand.png`` (hand
    position vs reference over time), ``hand_path.png`` (:func:`plot_hand_path`). Drawn when
    their data exist: ``aan_stiffness.png`` (``task`` keeps a ``stiffness_history``,
    :func:`plot_aan_stiffness`), ``cuffs.png`` (cuff forces against the body-region limits,
    runs with cuffs only, :func:`plot_cuffs`), ``stiffness_ellipses.png`` (target and
    achieved hand stiffness, :func:`plot_stiffness_ellipses`; runs with a Cartesian target only).

    Args:
        log: The run's :class:`~exo_vsa.sim.log.SimLog`.
        directory: Output folder (created).
        exo: The simulated :class:`~exo_vsa.robot.ExoModel` (joint indices of ``q``).
        task: The task object that ran (its stiffness history, a tunnel's geometry).
        workers: Processes drawing the figures (:func:`exo_vsa.plotting.run_jobs`; default
            one: this process).
    """
    return draw_all(plot_jobs(log, directory, exo, task), workers)


@dataclass(frozen=True)
class PlotContext:
    """What the run's figures read besides the log (small and picklable: a worker process
    draws them, :func:`plot_jobs`).

    Attributes:
        q_indices: Index in ``q`` of each actuated joint (None: the first joints, in order).
        stiffness_history: The assist-as-needed task's ``(t [s], K [N/m])`` rows (None: the task
            keeps none).
        tunnel: A haptic tunnel's ``(path (M, 3) [m], tangent (3,), wall offset [m])``, else None.
    """

    q_indices: tuple[int, ...] | None = None
    stiffness_history: np.ndarray | None = None
    tunnel: tuple[np.ndarray, np.ndarray, float] | None = None


def plot_context(exo: Any | None = None, task: Any | None = None) -> PlotContext:
    """The :class:`PlotContext` of a simulated ``exo`` (its ``q`` indices) and the ``task``
    that ran (its stiffness history, a tunnel's geometry)."""
    history = getattr(task, "stiffness_history", None)
    kept = history is not None and len(history) > 0
    return PlotContext(
        q_indices=tuple(int(i) for i in exo.q_indices) if exo is not None else None,
        stiffness_history=np.array(history, dtype=float) if kept else None,
        tunnel=_tunnel_geometry(task),
    )


def plot_jobs(
    log: Any,
    directory: str | Path,
    exo: Any | None = None,
    task: Any | None = None,
    context: PlotContext | None = None,
) -> list[Callable[[], list[Path]]]:
    """:func:`plot_run`'s figures as independent jobs (each draws one figure, or none, and
    returns its paths; :func:`exo_vsa.plotting.run_jobs`), the costliest first. ``context``
    (:func:`plot_context`) replaces ``exo`` and ``task``."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    context = context if context is not None else plot_context(exo, task)
    n = len(log.joint_names)
    q_index = list(context.q_indices) if context.q_indices is not None else list(range(n))
    jobs: list[Callable[[], list[Path]]] = [
        lambda: _optional(plot_stiffness_ellipses(log, out / "stiffness_ellipses.png")),
        lambda: [plot_joints(log, out, q_index)],
        lambda: [plot_stiffness(log, out)],
        lambda: [plot_torques(log, out)],
        lambda: [plot_interaction(log, out)],
        lambda: [plot_allocator(log, out)],
        lambda: [plot_hand(log, out)],
        lambda: [_draw_hand_path(log, out, context.tunnel)],
    ]
    history = context.stiffness_history
    if history is not None:
        jobs.append(lambda: [_draw_aan_stiffness(log, history, out)])
    jobs.append(lambda: plot_cuffs(log, out))
    return jobs


def warm_up() -> None:
    """Pay matplotlib's one-time costs now: import it, then draw (to memory) a small figure with
    what the run's figures use (linear and log axes, mathtext tick labels, a legend, a bar
    label, the font sizes). A worker forked before the data exist calls it
    (:class:`exo_vsa.plotting.StandbyWorkers`)."""
    import io

    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(3, 2))
    fig.suptitle("warm-up")
    axes[0].plot([0.0, 1.0], [1.0, 100.0], "--", label="a [N·m]")
    axes[0].set_yscale("log")
    axes[0].legend(fontsize=7)
    axes[0].set_title("µs", fontsize=9)
    bars = axes[1].bar(["a"], [1])
    axes[1].bar_label(bars, ["1"], fontsize=8)
    axes[1].set_xlabel("x", fontsize=8)
    axes[1].tick_params(labelsize=7)
    fig.savefig(io.BytesIO(), dpi=110)
    plt.close(fig)


def _optional(path: Path | None) -> list[Path]:
    return [] if path is None else [path]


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


#: Solves at which :func:`plot_stiffness_ellipses` draws the ellipses (default).
ELLIPSE_MOMENTS = 4


def plot_stiffness_ellipses(
    log: Any, path: str | Path, moments: int = ELLIPSE_MOMENTS
) -> Path | None:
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
    args, kwargs = _ellipses(len(picks))
    fig, axes = subplots(*args, **kwargs)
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
    margins(fig, left=0.55, right=0.15, top=0.75, bottom=0.5, hspace=0.75, wspace=0.55)
    return save(fig, Path(path), tight=False)


def plot_allocator(log: Any, directory: Path) -> Path:
    """``allocator.png``: status counts, solve-time and tick-time histograms [µs] (tick 0, the
    kernels' compile or cache load, left out: ``first_tick_s`` in ``metrics.json``)."""
    fig, axes = subplots(*_ALLOCATOR[0], **_ALLOCATOR[1])
    fig.suptitle(f"{log.task}: allocator")
    status = np.asarray(log.allocator_status)
    labels = ("solved", "safe command", "between solves")
    counts = [int(np.sum(status == 1)), int(np.sum(status == 0)), int(np.sum(status == -1))]
    bars = axes[0].bar(labels, counts, color=["tab:green", "tab:red", "0.7"])
    axes[0].bar_label(bars, [f"{c}" for c in counts], fontsize=8)
    axes[0].set_ylabel("ticks [-]")
    axes[0].set_title("status", fontsize=10)
    axes[0].tick_params(axis="x", labelrotation=20, labelsize=8)
    # tick 0 compiles (or loads) the kernels and runs the first solve: metrics.json's
    # first_tick_s, left out of both distributions
    for ax, values, name in (
        (axes[1], log.allocator_time[1:], "solve time"),
        (axes[2], log.tick_time[1:], "tick wall time"),
    ):
        micro = np.asarray(values, dtype=float) * 1e6
        micro = micro[np.isfinite(micro)]
        ax.set_xlabel(f"{name} [µs]")
        ax.set_title(name, fontsize=10)
        if micro.size == 0:
            ax.text(0.5, 0.5, "no samples", ha="center", transform=ax.transAxes)
            continue
        # log-spaced bins: a first solve (compilation, cold caches) can be 1000x the median
        low, high = max(float(micro.min()), 0.1), max(float(micro.max()), 0.2)
        ax.hist(np.clip(micro, low, high), bins=np.geomspace(low, high * 1.01, 40), alpha=0.8)
        ax.set_xscale("log")
        for q, style in ((50, "-"), (99, "--")):
            value = float(np.percentile(micro, q))
            ax.axvline(value, color="k", ls=style, lw=1, label=f"p{q} {value:.0f} µs")
        ax.set_ylabel("count [-]")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    margins(fig, left=0.75, top=0.55, bottom=0.95, wspace=0.75)
    return save(fig, directory / "allocator.png", tight=False)


def _tunnel_geometry(task: Any) -> tuple[np.ndarray, np.ndarray, float] | None:
    """(path (M, 3) [m], tangent (3,), wall offset [m]) of a haptic tunnel task, else None."""
    path, tangent = getattr(task, "path", None), getattr(task, "tangent", None)
    params = getattr(task, "params", None)
    across = getattr(params, "stiffness_across", None)
    if path is None or tangent is None or not across:
        return None
    return np.asarray(path), np.asarray(tangent), TUNNEL_WALL_FORCE / float(across)


def plot_hand_path(log: Any, directory: Path, task: Any | None = None) -> Path:
    """``hand_path.png``: the hand path from above (forward, medial) and from the side
    (forward, up) [mm] relative to the reference's start, with the reference and, for a
    haptic tunnel, its walls (the offset where it pushes back with :data:`TUNNEL_WALL_FORCE`)."""
    return _draw_hand_path(log, directory, _tunnel_geometry(task))


def _draw_hand_path(
    log: Any, directory: Path, tunnel: tuple[np.ndarray, np.ndarray, float] | None
) -> Path:
    """:func:`plot_hand_path` with the tunnel's geometry (:func:`_tunnel_geometry`) or None."""
    # every stride-th sample: a 1 kHz path is smooth far below a pixel at that spacing
    stride = max(1, len(log.t) // ENVELOPE_POINTS)
    hand = np.asarray(log.hand_position, dtype=float)[::stride]
    reference = np.asarray(log.hand_ref, dtype=float)[::stride]
    has_ref = bool(np.isfinite(reference).all(axis=1).any())
    origin = reference[np.isfinite(reference).all(axis=1)][0] if has_ref else hand[0]
    fig, axes = subplots(*_HAND_PATH[0], **_HAND_PATH[1])
    fig.suptitle(f"{log.task}: hand path (exoskeleton frame, relative to the start)")
    views = ((0, 1, "from above", "medial y [mm]"), (0, 2, "from the side", "up z [mm]"))
    for ax, (i, j, title, ylabel) in zip(axes, views, strict=True):
        ax.plot(*((hand[:, [i, j]] - origin[[i, j]]) * 1e3).T, lw=1.2, label="hand")
        if has_ref:
            ax.plot(
                *((reference[:, [i, j]] - origin[[i, j]]) * 1e3).T, "k--", lw=1, label="reference"
            )
        if tunnel is not None:
            path, tangent, offset = tunnel
            normal = np.cross([0.0, 0.0, 1.0], tangent) if j == 1 else np.array([0.0, 0.0, 1.0])
            for sign in (-1, 1):
                wall = (path + sign * offset * normal - origin)[:, [i, j]] * 1e3
                ax.plot(*wall.T, color="tab:red", lw=1.5, label="tunnel wall" if sign < 0 else None)
        ax.plot(0, 0, "ko", ms=4)
        ax.set_xlabel("forward x [mm]")
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize=10)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    if tunnel is not None:
        fig.text(
            0.5,
            0.01,
            f"Tunnel walls at ±{tunnel[2] * 1e3:.0f} mm: where the across-path stiffness "
            f"pushes back with {TUNNEL_WALL_FORCE:g} N (the tunnel is a spring, not a wall).",
            ha="center",
            fontsize=8,
        )
    margins(fig, left=0.8, top=0.55, bottom=0.55 + 0.25 * (tunnel is not None), wspace=0.9)
    return save(fig, directory / "hand_path.png", tight=False)


def plot_aan_stiffness(log: Any, task: Any, directory: Path) -> Path:
    """``aan_stiffness.png``: the task's assist-as-needed stiffness K(t) [N/m] and the hand
    stiffness the allocator achieved (eigenvalues of the logged Cartesian stiffness)."""
    return _draw_aan_stiffness(log, np.asarray(task.stiffness_history, dtype=float), directory)


def _draw_aan_stiffness(log: Any, history: np.ndarray, directory: Path) -> Path:
    """:func:`plot_aan_stiffness` with the task's ``(t [s], K [N/m])`` rows."""
    fig, ax = subplots(*_AAN[0], **_AAN[1])
    ax.semilogy(history[:, 0], history[:, 1], color="k", lw=2, label="asked K (isotropic)")
    stiffness = np.asarray(log.cartesian_stiffness, dtype=float)
    finite = np.isfinite(stiffness).all(axis=(1, 2))
    if finite.any():
        sym = 0.5 * (stiffness[finite] + np.swapaxes(stiffness[finite], 1, 2))
        eig = np.linalg.eigvalsh(sym)
        for k, name in enumerate(("softest", "middle", "stiffest")):
            _line(
                ax,
                log.t[finite],
                np.clip(eig[:, k], 1e-1, None),
                lw=0.8,
                label=f"achieved, {name} axis",
            )
    ax.set_xlabel("time [s]")
    ax.set_ylabel("hand stiffness [N/m]")
    ax.set_title(f"{log.task}: assist-as-needed stiffness")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    margins(fig, left=0.9, top=0.45, bottom=0.55)
    return save(fig, directory / "aan_stiffness.png", tight=False)


def plot_actuator(
    directory: str | Path, log: Any | None = None, exo: Any | None = None, params: Any | None = None
) -> list[Path]:
    """Write the actuator's figures: ``torque_speed.png`` (:func:`plot_torque_speed`) and
    ``torque_bode.png`` (:func:`plot_torque_bode`); returns the paths. Simulates the torque loop
    (about 1.5 s): the run report adds these, ``exo-vsa demo`` does not."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    return [plot_torque_speed(out, log, exo, params), plot_torque_bode(out, params)]


def plot_torque_speed(
    directory: Path, log: Any | None = None, exo: Any | None = None, params: Any | None = None
) -> Path:
    """``torque_speed.png``: the envelope (:func:`~exo_vsa.experiments.frequency.
    torque_speed_envelope`), Table I's ratings, and the run's |spring torque| against |joint
    speed| per joint when a log is given."""
    from exo_vsa.experiments.frequency import torque_speed_envelope

    plt = pyplot()
    envelope = torque_speed_envelope(params)
    rpm = 60.0 / (2.0 * np.pi)
    fig, ax = plt.subplots(figsize=(7.5, 4.6))
    speed = np.append(envelope.speed, envelope.speed[-1]) * rpm
    torque = np.append(envelope.torque, 0.0)
    label = (
        "envelope: continuous current"
        + (", back-EMF at the supply voltage" if envelope.voltage_limited else "")
        + ", motor speed limits"
    )
    ax.fill_between(speed, torque, color="tab:blue", alpha=0.12)
    ax.plot(speed, torque, color="tab:blue", lw=2, label=label)
    ax.plot(43.0, 55.7, "k*", ms=12, label="Table I: 55.7 N·m (held), 43 rpm (unloaded)")
    if log is not None:
        v = np.asarray(log.v, dtype=float)
        q_idx = list(exo.q_indices) if exo is not None else list(range(len(log.joint_names)))
        for j, name in enumerate(log.joint_names):
            speed_j = np.abs(v[:, q_idx[j]]) * rpm
            ax.plot(speed_j, np.abs(log.spring_torque[:, j]), ".", ms=3, label=f"run: {name}")
    ax.set_xlabel("output speed [rpm]")
    ax.set_ylabel("output torque (on the link, magnitude) [N·m]")
    ax.set_title("DSO-VSA torque-speed envelope (constant stiffness)")
    ax.set_xlim(0, max(50.0, 1.1 * speed.max()))
    ax.set_ylim(0, 65)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="center right")
    if not envelope.voltage_limited:
        fig.text(
            0.5,
            0.01,
            "The motor parameters carry no supply voltage: current and speed limits only "
            "(a rectangle), no back-EMF line.",
            ha="center",
            fontsize=7.5,
        )
    return save(
        fig, directory / "torque_speed.png", caption_lines=int(not envelope.voltage_limited)
    )


#: Pivots of the Bode plot [m]: a low and a high stiffness.
BODE_PIVOTS = (0.020, 0.045)


def plot_torque_bode(directory: Path, params: Any | None = None) -> Path:
    """``torque_bode.png``: gain [dB] and phase [deg] of the held-output torque loop at a low
    and a high stiffness (:func:`~exo_vsa.experiments.frequency.torque_frequency_response`)."""
    from exo_vsa.experiments.frequency import torque_frequency_response

    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(7.5, 5.6), sharex=True)
    for pivot in BODE_PIVOTS:
        response = torque_frequency_response(pivot, params)
        label = (
            f"{pivot * 1e3:.0f} mm pivot, {response.stiffness:.3g} N·m/rad "
            f"(-3 dB at {response.bandwidth_hz:.1f} Hz)"
        )
        axes[0].semilogx(response.frequency, 20 * np.log10(response.gain), "o-", label=label)
        axes[1].semilogx(response.frequency, response.phase_deg, "o-", label=label)
    axes[0].axhline(-3.0, color="k", ls=":", lw=1)
    axes[0].set_ylabel("gain |torque / command| [dB]")
    axes[1].set_ylabel("phase [deg]")
    axes[1].set_xlabel("frequency [Hz]")
    axes[0].set_title(
        f"Torque loop, output held, {response.amplitude:g} N·m per component (simulated)"
    )
    axes[0].legend(fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    fig.text(
        0.5,
        0.005,
        "The torque loop's gain scales with the stiffness (torque rate = stiffness x "
        "internal-gear rate),\nso the softer spring gives the lower torque bandwidth.",
        ha="center",
        fontsize=7.5,
    )
    return save(fig, directory / "torque_bode.png", caption_lines=2)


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
        line = _line(axes[0], log.t, np.linalg.norm(force[:, c], axis=1), label=name)
        colour = line.get_color()
        axes[0].axhline(quasi[name], color=colour, ls="--", lw=0.8, label=f"{name} quasi-static")
        axes[0].axhline(transient[name], color=colour, ls=":", lw=0.8, label=f"{name} transient")
        _line(axes[1], log.t, np.linalg.norm(moment[:, c], axis=1), label=name)
    peak = float(np.nanmax(np.linalg.norm(force, axis=2)))
    # the quasi-static limits always in view, the transient ones when the force comes near
    axes[0].set_ylim(0.0, max(1.2 * peak, 1.1 * max(quasi.values())))
    axes[0].set_ylabel("|force| [N]\n(limits: ISO/TS 15066)")
    axes[1].set_ylabel("|moment| [N·m]")
    axes[0].legend(fontsize=7, ncol=3)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    return [save(fig, Path(directory) / "cuffs.png", tight=False)]
