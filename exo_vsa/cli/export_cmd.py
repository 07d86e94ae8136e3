"""``exo-vsa export LOG --csv FILE | --parquet FILE``: a saved log as a table.

LOG is a ``log.npz`` or the folder holding it (``exo-vsa demo``/``run`` output). Columns carry
their SI unit in the name (:mod:`exo_vsa.tables`); the Parquet file also holds the metadata and
metrics. Needs the ``tables`` extra (pandas, pyarrow).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from exo_vsa.exceptions import ParameterError


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``export`` subcommand."""
    parser = subparsers.add_parser(
        "export", help="write a saved log as CSV or Parquet (units in the column names)"
    )
    parser.add_argument("log", type=Path, metavar="LOG", help="log.npz or its folder")
    parser.add_argument("--csv", type=Path, metavar="FILE", help="write a CSV file")
    parser.add_argument("--parquet", type=Path, metavar="FILE", help="write a Parquet file")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Read the log and write the requested tables (progress lines on stderr)."""
    from exo_vsa import tables
    from exo_vsa.sim import SimLog

    if args.csv is None and args.parquet is None:
        raise ParameterError("export", "no output", "--csv FILE and/or --parquet FILE")
    # refuse a missing extra before reading the log
    tables.require("pandas", "exo-vsa export")
    if args.parquet is not None:
        tables.require("pyarrow", "exo-vsa export --parquet")
    log = SimLog.load(args.log)
    if args.csv is not None:
        print(f"wrote {tables.write_csv(log, args.csv)}", file=sys.stderr)
    if args.parquet is not None:
        print(f"wrote {tables.write_parquet(log, args.parquet)}", file=sys.stderr)
    return 0
