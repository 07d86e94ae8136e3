"""``exo-vsa view LOG [--host H] [--port P] [--open] [--serve]``: replay a SimLog in meshcat."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``view`` subcommand."""
    parser = subparsers.add_parser(
        "view", help="replay a run's .npz log in the live meshcat viewer, looping until Ctrl-C"
    )
    parser.add_argument("log", type=Path, help="SimLog .npz written by a demo")
    parser.add_argument(
        "--host", default="127.0.0.1", help="address to serve on (default 127.0.0.1)"
    )
    parser.add_argument(
        "--port", type=int, default=None, help="HTTP port in [1, 65535] (default: from 7000)"
    )
    parser.add_argument("--open", action="store_true", help="open a browser if one exists")
    parser.add_argument(
        "--serve", action="store_true", help="serve even with no display or browser (SSH tunnel)"
    )
    parser.add_argument("--loops", type=int, default=None, help="stop after N passes")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Serve the log's model and loop its motion until Ctrl-C (or ``--loops``)."""
    from exo_vsa.viz.scene import load_log
    from exo_vsa.viz.viewer import check_port, replay_loop, start_live_viewer

    check_port(args.port)  # before anything is loaded or served
    log = load_log(args.log)
    if "urdf_xml" not in log:
        from exo_vsa.exceptions import ParameterError

        raise ParameterError("log", str(args.log), "a SimLog with urdf_xml")
    joint_names = [str(n) for n in log["joint_names"]] if "joint_names" in log else None
    hand_frame = str(log["hand_frame"].item()) if "hand_frame" in log else None
    explicit = args.serve or args.host != "127.0.0.1" or args.port is not None
    viewer = start_live_viewer(
        str(log["urdf_xml"].item()),
        force=explicit,
        joint_names=joint_names,
        hand_frame=hand_frame,
        host=args.host,
        port=args.port,
    )
    if viewer is None:
        return 0
    try:
        with viewer:  # the server is stopped on leaving, Ctrl-C included
            if args.open:
                viewer.open_browser()
            print("exo_vsa viewer: looping the replay; Ctrl-C to stop", flush=True)
            replay_loop(viewer, log, loops=args.loops)
    except KeyboardInterrupt:  # Ctrl-C before the loop started: the same clean stop
        print("\nexo_vsa viewer: stopped")
    return 0
