"""``exo-vsa datasheet [--json] [--plot DIR]``: the DSO-VSA's static characteristics."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from exo_vsa.actuator import DSOVSAParams, datasheet
from exo_vsa.actuator.datasheet import plot_curves
from exo_vsa.units import jsonable


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``datasheet`` subcommand."""
    parser = subparsers.add_parser(
        "datasheet", help="print the DSO-VSA datasheet (SI and the paper's units)"
    )
    parser.add_argument("--json", action="store_true", help="print JSON (unbounded -> null)")
    parser.add_argument("--plot", type=Path, metavar="DIR", help="write Fig. 3 curves as PNG")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the datasheet and optionally write its plots."""
    from exo_vsa.experiments.paper import stiffness_variation_time

    params = DSOVSAParams()
    sheet = datasheet(params)
    # The dynamic column of Table II, from the actuator model (a simulated 0 -> 60 mm stroke).
    sheet["stiffness_variation_time_s"] = stiffness_variation_time(params)
    if args.json:
        print(json.dumps(jsonable(sheet), indent=2, allow_nan=False))
    else:
        width = max(len(key) for key in sheet)
        print("DSO-VSA datasheet (SI keys, and the paper's mm and N·m/deg keys)")
        for key, value in sheet.items():
            text = f"{value:.6g}" if isinstance(value, float) else str(value)
            print(f"  {key:<{width}}  {text}")
    if args.plot is not None:
        for path in plot_curves(None, args.plot):
            print(f"wrote {path}", file=sys.stderr)  # stdout holds the datasheet only
    return 0
