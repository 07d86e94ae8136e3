"""``exo-vsa fit --height H --mass M [--side left] [--misalignment SPEC] --out FILE.urdf``: the
exoskeleton fitted to a patient.

Writes the controller's model (the arm welded, loadable by ``load_exoskeleton``) to ``FILE.urdf``
and the physical model (exoskeleton and arm as two chains, the cuff frames, the misalignment
built in; :mod:`exo_vsa.robot.coupling`) to ``FILE.coupled.urdf``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from exo_vsa.robot import Anthropometry, load_exoskeleton


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``fit`` subcommand."""
    parser = subparsers.add_parser(
        "fit", help="write the exoskeleton + patient's arm as one standalone URDF"
    )
    parser.add_argument("--height", type=float, default=Anthropometry.height, help="stature [m]")
    parser.add_argument("--mass", type=float, default=Anthropometry.mass, help="body mass [kg]")
    parser.add_argument("--side", choices=("right", "left"), default="right", help="the arm")
    parser.add_argument(
        "--misalignment",
        default="",
        metavar="SPEC",
        help="exo joint centres off the anatomical ones, e.g. 'elbow=0,0,-0.02' (2 cm distal) "
        "or 'shoulder=0.01,0,0;elbow_tilt=0,0.05,0' [m, rad]; default none",
    )
    parser.add_argument("--out", type=Path, required=True, metavar="FILE.urdf")
    parser.add_argument("--urdf", type=Path, default=None, help="exoskeleton URDF (default: ours)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Fit, attach the arm, write the URDF and print the figures (mm and kg at this edge)."""
    from exo_vsa.robot.misalignment import Misalignment
    from exo_vsa.sim.log import ensure_writable

    patient = Anthropometry(
        height=args.height,
        mass=args.mass,
        side=args.side,
        misalignment=Misalignment.parse(args.misalignment),
    )
    ensure_writable(args.out.parent)  # before the fit, not after it
    exo = load_exoskeleton(args.urdf, patient=patient)  # refuses a bar that would give NaN
    args.out.write_text(exo.urdf_xml, encoding="utf-8")
    coupled = args.out.with_suffix(".coupled.urdf")
    if exo.coupling is not None:
        coupled.write_text(exo.coupling.xml, encoding="utf-8")
    total = sum(inertia.mass for inertia in exo.model.inertias)
    print(f"patient: height {patient.height:.3f} m, mass {patient.mass:.1f} kg")
    print(f"  upper arm length {patient.upper_arm_length * 1e3:.1f} mm")
    print(f"  forearm length   {patient.forearm_length * 1e3:.1f} mm")
    print(f"  arm mass         {patient.arm_mass:.3f} kg")
    print(f"model mass (exo + arm) {total:.3f} kg, joints {', '.join(exo.joint_names)}")
    m = patient.misalignment
    print(f"  side {patient.side}; misalignment shoulder {m.shoulder} m, elbow {m.elbow} m")
    print(f"wrote {args.out}")
    if exo.coupling is not None:
        print(f"wrote {coupled} (exoskeleton and arm as two chains, cuffs, misalignment)")
    return 0
