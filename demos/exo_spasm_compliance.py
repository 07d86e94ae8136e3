"""An elbow spasm during passive ROM: the same spasm at low and at high joint stiffness.

Runs ``passive-rom`` twice with a relaxed arm plus a 15 N·m elbow flexor spasm at t = 2 s, once
at 3000 N·m/rad and once at 100 N·m/rad, and prints the peak interaction torque of each.
"""

from pathlib import Path

from exo_vsa.patients import CompositePatient, PatientModel, RelaxedArm, SpasmEvent, SpasmParams
from exo_vsa.robot import load_exoskeleton
from exo_vsa.sim import simulate
from exo_vsa.tasks import PassiveROMParams, PassiveROMTask

OUT = Path("out") / "demos" / "spasm"


class SpasmROMTask(PassiveROMTask):
    """Passive ROM whose default patient has an elbow flexor spasm at t = 2 s."""

    def patient(self) -> PatientModel:
        return CompositePatient([RelaxedArm(), SpasmEvent(SpasmParams(joint=3, onset=2.0))])


def main() -> None:
    exo = load_exoskeleton()
    for stiffness in (3000.0, 100.0):  # [N·m/rad]
        task = SpasmROMTask(params=PassiveROMParams(joint_stiffness=stiffness))
        out = OUT / f"k{stiffness:.0f}"
        log = simulate(exo, task, 4.0, out_dir=out)  # [s]
        peak = log.metrics.get("interaction_torque_peak_Nm")
        print(f"stiffness {stiffness:.0f} N·m/rad: peak interaction torque {peak} N·m -> {out}/")


if __name__ == "__main__":
    main()
