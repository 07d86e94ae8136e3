"""``exo-vsa demo TASK``: run a rehabilitation task, write its log, metrics, plots, replay."""

from __future__ import annotations

import argparse
import functools
import inspect
import json
import os
import sys
from collections.abc import Callable
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import TYPE_CHECKING, Any

from exo_vsa.exceptions import OutputError, ParameterError
from exo_vsa.summary import COMMON, clinical_rows, text_table
from exo_vsa.units import jsonable

if TYPE_CHECKING:
    from exo_vsa.report import PlotContext


def task_list() -> str:
    """The task ids and their one-line summaries, one per line."""
    from exo_vsa.tasks import TASKS

    width = max((len(name) for name in TASKS), default=4)
    return "\n".join(f"  {name:<{width}}  {cls.summary}" for name, cls in TASKS.items())


def summary_table(title: str, metrics: dict[str, Any], task_keys: list[str]) -> str:
    """The run's common metrics then the task's own, in clinical units (mm, deg, N·m, N)."""
    rows = clinical_rows(metrics, [*COMMON, *task_keys])
    return title + "\n" + text_table(rows, ("quantity", "value", "unit"))


def _write_replay(path: Path, log: Any, task: str) -> Any:
    """The run's self-contained HTML replay (:func:`exo_vsa.viz.write_html_replay`)."""
    from exo_vsa.viz import write_html_replay

    return write_html_replay(path, None, log.viz_mapping(), title=f"exo_vsa {task}")


def _prepare_outputs(replay: bool, joints: int) -> None:
    """What the output workers do while the run is simulated: import and warm up matplotlib
    (:func:`exo_vsa.report.warm_up`), build the figures' frames for ``joints`` actuated joints
    (:func:`exo_vsa.report.prepare_run_figures`) and, for a replay, import meshcat."""
    from exo_vsa.report import prepare_run_figures, warm_up

    warm_up()
    if replay:
        import exo_vsa.viz.replay  # noqa: F401 - meshcat and its dependencies: 0.3 s
    prepare_run_figures(joints)


def _output_jobs(
    log: Any, out: Path, replay: Path | None, context: PlotContext, task: str
) -> list[Callable[[], Any]]:
    """The run's outputs as jobs, the costliest first: the replay (when ``replay`` is a path)
    then the figures (:func:`exo_vsa.report.plot_jobs` with ``context``)."""
    from exo_vsa.report import plot_jobs

    jobs: list[Callable[[], Any]] = []
    if replay is not None:
        jobs.append(lambda: _write_replay(replay, log, task))
    return jobs + list(plot_jobs(log, out, context=context))


#: Runs longer than this [s] hand their log to the output workers as the saved file, after
#: the save, instead of pickled before it (about 1.3 MB per simulated second would be held
#: twice in memory).
HANDOVER_LIMIT = 60.0


def _saved_output_jobs(
    out: Path, replay: Path | None, context: PlotContext, task: str
) -> list[Callable[[], Any]]:
    """:func:`_output_jobs` of the log saved in ``out`` (read in the worker)."""
    from exo_vsa.sim.log import LOG_FILE, SimLog

    return _output_jobs(SimLog.load(out / LOG_FILE), out, replay, context, task)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``demo`` subcommand."""
    parser = subparsers.add_parser("demo", help="run a rehabilitation task in simulation")
    parser.add_argument("task", nargs="?", help="task id (see --list)")
    parser.add_argument("--list", action="store_true", help="list the tasks and exit")
    parser.add_argument("--duration", type=float, help="simulated time [s] (task default)")
    parser.add_argument("--height", type=float, help="patient height [m] (default 1.75)")
    parser.add_argument("--mass", type=float, help="patient body mass [kg] (default 75)")
    parser.add_argument(
        "--impairment", type=float, help="patient impairment in [0, 1] (0 none, 1 paralysed)"
    )
    parser.add_argument("--out", type=Path, help="output folder (default out/<task>)")
    parser.add_argument("--html", type=Path, help="also write a self-contained HTML replay")
    parser.add_argument(
        "--report",
        type=Path,
        metavar="FILE.html",
        help="also write one self-contained HTML page: metrics, plots (with the actuator's "
        "torque-speed envelope and Bode plot) and the replay (--html, else OUT/replay.html)",
    )
    parser.add_argument(
        "--json", action="store_true", help="print the metrics as JSON (SI units, as metrics.json)"
    )
    parser.add_argument(
        "--live",
        action="store_true",
        help="watch the run in the live viewer (127.0.0.1), paced to real time",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the task and write its outputs."""
    from exo_vsa.tasks import TASKS

    if args.list:
        print(task_list())
        return 0
    if not args.task:
        print("exo-vsa demo: give a task name, one of:", file=sys.stderr)
        print(task_list(), file=sys.stderr)
        return 2
    if args.task not in TASKS:
        raise ParameterError("TASK", args.task, f"one of {sorted(TASKS)}")
    from exo_vsa.cli._guarded import run_reporting
    from exo_vsa.plotting import StandbyWorkers
    from exo_vsa.report import plot_context
    from exo_vsa.robot import Anthropometry, load_exoskeleton
    from exo_vsa.sim import SimSettings, Simulator
    from exo_vsa.sim.log import ensure_writable

    defaults = Anthropometry()
    patient = Anthropometry(
        height=args.height if args.height is not None else defaults.height,
        mass=args.mass if args.mass is not None else defaults.mass,
    )
    cls = TASKS[args.task]
    kwargs = {}
    if args.impairment is not None:
        if "impairment" not in inspect.signature(cls).parameters:
            raise ParameterError("--impairment", args.impairment, f"not used by {args.task}")
        kwargs["impairment"] = args.impairment
    task = cls(**kwargs)
    out = ensure_writable(args.out or Path("out") / args.task)  # before any work is done
    for extra in (args.html, args.report):
        if extra is not None:
            ensure_writable(extra.parent)
    with_replay = args.html is not None or args.report is not None
    replay = args.html if args.html is not None else out / "replay.html"
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    exo = load_exoskeleton(anthropometry=patient)
    joints = len(exo.joint_names)
    # forked now, before the live viewer's threads: the workers import and warm up matplotlib
    # (and meshcat) on the other core while this process simulates
    prepare = functools.partial(_prepare_outputs, with_replay, joints)
    with StandbyWorkers(min(2, cores or 1), prepare) as workers:
        viewer = None
        if args.live:
            from exo_vsa.viz import start_live_viewer

            viewer = start_live_viewer(exo.urdf_xml, hand_frame=exo.hand_frame)
        settings = SimSettings(realtime=viewer is not None)
        from exo_vsa._numba import cache_is_warm

        cold = not cache_is_warm()
        if cold:
            print("compiling exo_vsa's kernels (once: they are cached)...", file=sys.stderr)

        replay_path = replay if with_replay else None

        def hand_over(log: Any) -> None:  # the figures are drawn while the log is saved
            workers.start(_output_jobs, log, out, replay_path, plot_context(exo, task), args.task)

        duration = task.default_duration if args.duration is None else args.duration
        early = duration <= HANDOVER_LIMIT  # a longer log goes to the workers as its file
        try:
            on_tick = None if viewer is None else viewer.on_state
            sim = Simulator(exo, task, settings=settings, duration=duration, on_tick=on_tick)
            # a stopped run saves its partial log
            log = run_reporting(sim, duration, out, hand_over if early else None)
        finally:
            if viewer is not None:
                viewer.close()
        if not early:
            context = plot_context(exo, task)
            workers.start(_saved_output_jobs, out, replay_path, context, args.task)
        if cold:
            print(f"compiled the kernels in {log.metrics['first_tick_s']:.1f} s", file=sys.stderr)
        try:
            results = workers.results()
        except (BrokenProcessPool, RuntimeError) as error:  # a worker died, or a job failed
            raise OutputError(  # there only: the log and metrics.json were saved
                out, f"the plots and replay were not all written ({error}); the log was"
            ) from error
    info = results.pop(0) if with_replay else None
    plots = [path for paths in results for path in paths]
    if args.json:
        print(json.dumps(jsonable(log.metrics), indent=2, allow_nan=False))
    else:
        title = f"{args.task}: {log.metrics['duration_s']:.1f} s simulated"
        print(summary_table(title, log.metrics, list(task.metrics(log))))
    print(
        f"wrote {out / 'log.npz'}, {out / 'metrics.json'} and {len(plots)} plots in {out}/",
        file=sys.stderr,
    )
    if info is not None:
        print(
            f"wrote {replay} ({info.size_bytes / 1e6:.2f} MB, {info.frames} frames at "
            f"{info.fps:g} fps)",
            file=sys.stderr,
        )
    if args.report is not None:
        from exo_vsa.report import plot_actuator
        from exo_vsa.run_report import write_run_report

        plots += plot_actuator(out, log, exo)
        rows = clinical_rows(log.metrics, [*COMMON, *task.metrics(log)])
        report = write_run_report(args.report, log, rows, plots, replay)
        print(
            f"wrote {args.report} ({report.size_bytes / 1e6:.2f} MB: metrics, "
            f"{len(report.figures)} plots, replay)",
            file=sys.stderr,
        )
    return 0
