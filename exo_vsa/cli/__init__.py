"""The ``exo-vsa`` command line. Each subcommand lives in its own module with a ``register``.

Nothing below the command line imports this package (layering: physics <- ... <- CLI).
"""

from __future__ import annotations

import argparse
import gc
import sys
from collections.abc import Sequence

from exo_vsa import __version__
from exo_vsa.cli import (
    datasheet_cmd,
    demo_cmd,
    export_cmd,
    faults_cmd,
    fit_cmd,
    reproduce_cmd,
    run_cmd,
    sweep_cmd,
    view_cmd,
)
from exo_vsa.cli._guarded import EXIT_SIGINT, EXIT_SIGTERM, Terminated, sigterm_raises
from exo_vsa.exceptions import ExoVsaError

#: Subcommand modules; each exposes ``register(subparsers)`` and sets ``func`` on its parser.
COMMANDS = [
    datasheet_cmd,
    demo_cmd,
    export_cmd,
    faults_cmd,
    fit_cmd,
    reproduce_cmd,
    run_cmd,
    sweep_cmd,
    view_cmd,
]


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser with every subcommand registered."""
    parser = argparse.ArgumentParser(prog="exo-vsa", description=__doc__)
    parser.add_argument("--version", action="version", version=f"exo_vsa {__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True)
    for module in COMMANDS:
        module.register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``exo-vsa`` console script; returns the process exit code.

    Exit codes: 0 done, 2 refused input or failed run (the message names it), 130 Ctrl-C, 143
    SIGTERM. Called as the program (``argv`` None: the console script, ``python -m``), it
    freezes the garbage collector's objects before returning, so that the interpreter's
    teardown skips the cyclic collector's passes over them (0.2-0.3 s after a demo's run;
    objects are still freed, only cycles left at exit are not collected).
    """
    args = build_parser().parse_args(argv)
    try:
        with sigterm_raises():
            code = int(args.func(args) or 0)
        if argv is None:  # the process ends next
            gc.freeze()
        return code
    except ExoVsaError as error:
        print(f"exo-vsa: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("exo-vsa: interrupted (Ctrl-C)", file=sys.stderr)
        return EXIT_SIGINT
    except Terminated:
        print("exo-vsa: terminated (SIGTERM)", file=sys.stderr)
        return EXIT_SIGTERM


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
