"""An elbow spasm during passive ROM, rendered at four joint stiffnesses: what compliance does.

Runs ``passive-rom`` with a relaxed arm plus a 15 N·m elbow flexor spasm at t = 2 s (50 ms rise,
1 s long) at: the stiffest the allocator allows (pivot 59 mm), 3000 N·m/rad, the softest
stiffness whose envelope still holds the spasm with the allocator's 80 % margin
(``vsm.stiffness_for_torque``), and 100 N·m/rad (below it). Prints the peak interaction torque
during the spasm and the deflection-stop contacts of each run.

What it shows (measured): a stiff drive holds the spasm with an interaction peak of about the
spasm torque (12.7 N·m at the stiffest, 14.9 N·m at 3000 N·m/rad); a soft spring lets the arm
accelerate into it, and the overshoot of the underdamped series spring runs into the deflection
stop even at the stiffness that holds the spasm statically (120 N·m/rad): hard impacts of
157-190 N·m. Compliance alone does not lower the interaction torque of a step-like spasm; it
needs travel and damping to go with it.
"""

from pathlib import Path

import numpy as np

from exo_vsa.actuator import vsm
from exo_vsa.allocation import AllocatorSettings
from exo_vsa.patients import CompositePatient, PatientModel, RelaxedArm, SpasmEvent, SpasmParams
from exo_vsa.robot import load_exoskeleton
from exo_vsa.sim import simulate
from exo_vsa.tasks import PassiveROMParams, PassiveROMTask

OUT = Path("out") / "demos" / "spasm"
SPASM = SpasmParams(joint=3, onset=2.0, duration=1.0, torque=15.0, rise_time=0.05)


class SpasmROMTask(PassiveROMTask):
    """Passive ROM whose default patient has an elbow flexor spasm at t = 2 s."""

    def patient(self) -> PatientModel:
        return CompositePatient([RelaxedArm(), SpasmEvent(SPASM)])


def main() -> None:
    exo = load_exoskeleton()
    params = exo.actuator_params[SPASM.joint]
    stiffest = float(vsm.stiffness(params, AllocatorSettings().pivot_max))
    holding = float(vsm.stiffness_for_torque(params, SPASM.torque / 0.8))
    for stiffness in (stiffest, 3000.0, holding, 100.0):  # [N·m/rad]
        task = SpasmROMTask(params=PassiveROMParams(joint_stiffness=stiffness))
        out = OUT / f"k{stiffness:.0f}"
        log = simulate(exo, task, 4.0, out_dir=out)  # [s]
        during = (log.t >= SPASM.onset) & (log.t <= SPASM.onset + SPASM.duration + 0.2)
        peak = float(np.abs(log.interaction_torque[during, SPASM.joint]).max())
        stops = int(log.hard_stop[:, SPASM.joint].sum())
        print(
            f"elbow stiffness {stiffness:8.0f} N·m/rad: peak interaction torque during the "
            f"spasm {peak:6.1f} N·m, deflection-stop ticks {stops:4d} -> {out}/"
        )


if __name__ == "__main__":
    main()
