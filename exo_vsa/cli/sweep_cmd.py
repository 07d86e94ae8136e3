"""``exo-vsa sweep STUDY.toml [--scheduler ADDRESS | --workers N] --out DIR``: run a study's
``[sweep]`` (:mod:`exo_vsa.sweep`), resuming what ``DIR`` holds; ``--only ROW`` runs one row."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from exo_vsa.units import jsonable

#: Columns printed of the results table (when present), after the swept parameters.
SHOWN = ("status", "duration_s", "wall_time_s", "tracking_rms_hand_m", "interaction_torque_rms_Nm")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``sweep`` subcommand."""
    parser = subparsers.add_parser(
        "sweep",
        help="run a study's [sweep] on local processes or a Dask cluster (resumable)",
        description=__doc__,
    )
    parser.add_argument("study", type=Path, metavar="STUDY.toml", help="a study with [sweep]")
    parser.add_argument("--out", type=Path, metavar="DIR", help="output folder ([outputs] dir)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=int, metavar="N", help="local worker processes (default: one per core)"
    )
    where.add_argument(
        "--scheduler", metavar="ADDRESS", help="a Dask scheduler, e.g. tcp://10.0.0.2:8786"
    )
    parser.add_argument(
        "--only", type=int, metavar="ROW", help="run row ROW alone, here (records it under DIR)"
    )
    parser.add_argument("--metric", help="the metric plotted (default tracking_rms_hand_m)")
    parser.add_argument("--logs", action="store_true", help="also keep every run's log.npz")
    parser.add_argument(
        "--no-progress", action="store_true", help="no progress bar (default: on a terminal)"
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Validate the study and every cell, run the rows not yet done, write the results."""
    from exo_vsa import sweep
    from exo_vsa.study import load_study

    study = load_study(args.study)
    out = args.out if args.out is not None else study.outputs.directory
    if args.only is not None:
        record = sweep.run_only(study, args.only, out)
        print(json.dumps(jsonable(record), indent=1, allow_nan=False))
        folder = sweep.row_directory(out, args.only)
        print(f"row {args.only}: {record['status']}; recorded in {folder}/", file=sys.stderr)
        return 0 if record["status"] == "ok" else 2
    if args.workers is not None and args.workers < 1:
        from exo_vsa.exceptions import StudyError

        raise StudyError("<command line>", "--workers", args.workers, "an integer >= 1")
    progress = False if args.no_progress else None
    client = None
    try:
        if args.scheduler:
            client, executor = sweep.dask_executor(args.scheduler)
            result = sweep.run_sweep(
                study, out, executor=executor, progress=progress, save_logs=args.logs,
                metric=args.metric,
            )  # fmt: skip
        else:
            result = sweep.run_sweep(
                study, out, workers=args.workers, progress=progress, save_logs=args.logs,
                metric=args.metric,
            )  # fmt: skip
    finally:
        if client is not None:
            client.close()
    table = result.table
    shown = list(study.sweep) + [c for c in SHOWN if c in table.columns]
    print(table[["row", "patient", *shown]].to_string(index=False, float_format="%.4g"))
    throughput = result.throughput
    rate = f", {throughput:.2f} simulated s per wall s" if throughput else ""
    print(
        f"{len(result.records)} runs ({result.ran} run now, {result.skipped} resumed, "
        f"{result.not_ok} not ok) in {result.wall_time_s:.1f} s{rate}; "
        f"wrote {result.directory}/results.parquet, results.csv and {len(result.files) - 3} plots",
        file=sys.stderr,
    )
    return 0 if result.not_ok == 0 else 2
