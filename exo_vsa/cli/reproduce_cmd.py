"""``exo-vsa reproduce --out DIR``: re-run the paper's experiments in simulation."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from exo_vsa.summary import text_table
from exo_vsa.units import jsonable


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``reproduce`` subcommand."""
    parser = subparsers.add_parser(
        "reproduce",
        help="re-run the paper's experiments: a PNG each, metrics.json, reproduce.md",
    )
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    parser.add_argument(
        "--json", action="store_true", help="print metrics.json instead of the comparison table"
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the experiments; print the comparison with the paper (or ``--json`` the metrics)."""
    # imported here: the experiments (and tqdm) cost every other subcommand 25 ms otherwise
    from exo_vsa.experiments.reproduce import HEADERS, reproduce_with_table

    metrics, rows, written = reproduce_with_table(args.out)
    if args.json:
        print(json.dumps(jsonable(metrics), indent=2, allow_nan=False))
    else:
        print("DSO-VSA experiments in simulation against the paper (Table I where it gives one)")
        print(text_table(rows, HEADERS))
    for path in written:
        print(f"wrote {path}", file=sys.stderr)
    return 0
