"""``exo-vsa reproduce --out DIR``: re-run the paper's experiments in simulation."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from exo_vsa.experiments.reproduce import reproduce
from exo_vsa.units import jsonable


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``reproduce`` subcommand."""
    parser = subparsers.add_parser(
        "reproduce", help="re-run the paper's experiments: a PNG each and metrics.json"
    )
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the experiments and print the metrics."""
    metrics, written = reproduce(args.out)
    for path in written:
        print(f"wrote {path}")
    print(json.dumps(jsonable(metrics), indent=2, allow_nan=False))
    return 0
