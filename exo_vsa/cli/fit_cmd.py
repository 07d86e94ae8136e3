"""``exo-vsa fit --height H --mass M --out FILE.urdf``: the exoskeleton fitted to a patient."""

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
    parser.add_argument("--out", type=Path, required=True, metavar="FILE.urdf")
    parser.add_argument("--urdf", type=Path, default=None, help="exoskeleton URDF (default: ours)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Fit, attach the arm, write the URDF and print the figures (mm and kg at this edge)."""
    from exo_vsa.sim.log import ensure_writable

    patient = Anthropometry(height=args.height, mass=args.mass)
    ensure_writable(args.out.parent)  # before the fit, not after it
    exo = load_exoskeleton(args.urdf, patient=patient)  # refuses a bar that would give NaN
    args.out.write_text(exo.urdf_xml, encoding="utf-8")
    total = sum(inertia.mass for inertia in exo.model.inertias)
    print(f"patient: height {patient.height:.3f} m, mass {patient.mass:.1f} kg")
    print(f"  upper arm length {patient.upper_arm_length * 1e3:.1f} mm")
    print(f"  forearm length   {patient.forearm_length * 1e3:.1f} mm")
    print(f"  arm mass         {patient.arm_mass:.3f} kg")
    print(f"model mass (exo + arm) {total:.3f} kg, joints {', '.join(exo.joint_names)}")
    print(f"wrote {args.out}")
    return 0
