"""``exo-vsa run STUDY.toml [--out DIR] [--json] [--base]``: run a study file
(:mod:`exo_vsa.study`; a study with a ``[sweep]`` is ``exo-vsa sweep``'s)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from exo_vsa.exceptions import StudyError
from exo_vsa.units import jsonable


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``run`` subcommand."""
    parser = subparsers.add_parser(
        "run", help="run a study file (TOML: task, patients, settings, outputs)"
    )
    parser.add_argument("study", type=Path, metavar="STUDY.toml", help="the study file")
    parser.add_argument("--out", type=Path, metavar="DIR", help="output folder ([outputs] dir)")
    parser.add_argument(
        "--json", action="store_true", help="print every patient's metrics as JSON (SI units)"
    )
    parser.add_argument(
        "--base",
        action="store_true",
        help="a study with a [sweep] table: run its base study alone (exo-vsa sweep runs it all)",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Validate the study (all refusals before any simulation), run it, print the results."""
    from exo_vsa.cli.demo_cmd import summary_table
    from exo_vsa.study import load_study, run_study, with_overrides

    study = load_study(args.study)
    if study.sweep and not args.base:
        key = next(iter(study.sweep))
        raise StudyError(
            study.source,
            f"sweep.{key}",
            list(study.sweep[key]),
            f"no [sweep] table for exo-vsa run: run the sweep with `exo-vsa sweep {args.study} "
            f"--out DIR`, or its base study alone with `exo-vsa run --base {args.study}`",
        )
    if study.sweep:  # --base: the base study, written as run (without its [sweep])
        study = with_overrides(study, {}, keep_sweep=False)
    runs = run_study(study, args.out)
    if args.json:
        metrics = {r.patient: jsonable(r.log.metrics) for r in runs}
        print(json.dumps(metrics, indent=2, allow_nan=False))
    for index, result in enumerate(runs):
        if not args.json:
            if index:
                print()
            title = (
                f"{study.name} / {result.patient}: {study.task_name}, "
                f"{result.log.metrics['duration_s']:.1f} s simulated"
            )
            print(summary_table(title, result.log.metrics, list(result.task_metrics)))
        print(f"wrote {len(result.files)} files in {result.directory}/", file=sys.stderr)
    return 0
