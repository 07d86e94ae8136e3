"""``exo-vsa faults [--out DIR] [--quick]``: the fault campaign (issue 15)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from exo_vsa.safety.campaign import CAMPAIGN_FAULTS, TASKS, scenarios, write_campaign

#: ``--quick``: two faults on one task, right arm aligned (a smoke test of the campaign).
QUICK_FAULTS = ("encoder_dropout", "patient_spasm")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``faults`` subcommand."""
    parser = subparsers.add_parser(
        "faults",
        help="fault campaign: every fault kind on two tasks, supervisor off and on; "
        "writes faults.md and faults.json",
    )
    parser.add_argument(
        "--out", type=Path, default=Path("faults"), metavar="DIR", help="output folder"
    )
    parser.add_argument(
        "--quick", action="store_true", help=f"only {', '.join(QUICK_FAULTS)} on {TASKS[0]}"
    )
    parser.add_argument(
        "--fault",
        action="append",
        choices=sorted(CAMPAIGN_FAULTS),
        help="run only these campaign faults (repeatable)",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the campaign and print the table."""
    kinds = args.fault or (list(QUICK_FAULTS) if args.quick else None)
    tasks = TASKS[:1] if args.quick else TASKS
    from exo_vsa.safety.campaign import Variant

    selected = scenarios(kinds, tasks, [Variant()] if args.quick else None)
    rows, written = write_campaign(
        args.out, selected, progress=lambda line: print(line, file=sys.stderr)
    )
    print(written[0].read_text())
    for path in written:
        print(f"wrote {path}", file=sys.stderr)
    del rows  # a scenario that did not complete is a result (its row says so), not a failure
    return 0
