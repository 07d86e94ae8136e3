"""An elbow spasm during passive ROM at seven elbow stiffnesses: what compliance does.

Runs ``passive-rom`` (shoulder at 3000 N·m/rad) with a relaxed arm plus a 15 N·m elbow flexor
spasm at t = 1 s (50 ms rise, 0.8 s long), the elbow asked for stiffnesses from the rigid end
(pivot 59 mm, 64,000 N·m/rad) down to 25 N·m/rad, for two spasm models:

- an ideal torque source (``SpasmParams.stiffness = 0``): 15 N·m whatever the joint does;
- a yielding muscle (``stiffness = 40`` N·m/rad): its torque falls as the joint gives way.

Prints the peak elbow interaction torque during the spasm and the deflection-stop ticks, and
plots both against the elbow stiffness, plus the interaction torque over time
(``out/demos/spasm/spasm_compliance.png``).

What it shows (measured): with the yielding muscle a soft elbow lowers the peak from 13.4 N·m
(rigid) to 8.1 N·m at 40 and 5.3 N·m at 25 N·m/rad, no stop touched; around 300 N·m/rad the
underdamped series spring overshoots (16 N·m). With the ideal torque source compliance cannot
help: the static torque is 15 N·m at any stiffness, and below ~150 N·m/rad the spring's
envelope cannot hold it, so the arm runs into the deflection stop (185-400 N·m impacts).
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from exo_vsa.actuator import vsm
from exo_vsa.allocation import AllocatorSettings
from exo_vsa.patients import CompositePatient, RelaxedArm, SpasmEvent, SpasmParams
from exo_vsa.robot import load_exoskeleton
from exo_vsa.sim import SimSettings, simulate
from exo_vsa.tasks import PassiveROMParams, PassiveROMTask

OUT = Path("out") / "demos" / "spasm"
ELBOW = 3
MUSCLE_STIFFNESS = {"ideal torque source": 0.0, "yielding muscle, 40 N·m/rad": 40.0}


def run(exo, elbow_stiffness: float, muscle_stiffness: float):  # noqa: ANN001, ANN201
    """One 2.2 s run; returns the log and the peak elbow interaction torque [N·m]."""
    spasm = SpasmParams(
        joint=ELBOW, onset=1.0, duration=0.8, torque=15.0, rise_time=0.05,
        stiffness=muscle_stiffness,
    )  # fmt: skip
    patient = CompositePatient([RelaxedArm(), SpasmEvent(spasm)])
    stiffness = (3000.0, 3000.0, 3000.0, elbow_stiffness)  # [N·m/rad]
    task = PassiveROMTask(params=PassiveROMParams(joint_stiffness=stiffness))
    log = simulate(exo, task, 2.2, patient=patient, settings=SimSettings(progress=False))
    during = (log.t >= 1.0) & (log.t <= 2.0)
    return log, float(np.abs(log.interaction_torque[during, ELBOW]).max())


def main() -> None:
    exo = load_exoskeleton()
    rigid = float(vsm.stiffness(exo.actuator_params[ELBOW], AllocatorSettings().pivot_max))
    stiffnesses = [rigid, 3000.0, 300.0, 100.0, 60.0, 40.0, 25.0]  # [N·m/rad]
    OUT.mkdir(parents=True, exist_ok=True)
    fig, (ax_peak, ax_time) = plt.subplots(1, 2, figsize=(12, 4.5))
    for label, muscle in MUSCLE_STIFFNESS.items():
        peaks = []
        for k in stiffnesses:
            log, peak = run(exo, k, muscle)
            peaks.append(peak)
            stops = int(log.hard_stop[:, ELBOW].sum())
            print(
                f"{label:28s} elbow {k:8.0f} N·m/rad: peak interaction {peak:6.1f} N·m, "
                f"deflection-stop ticks {stops:4d}"
            )
            if k in (rigid, 40.0):
                ax_time.plot(
                    log.t, log.interaction_torque[:, ELBOW], label=f"{label}, {k:.0f} N·m/rad"
                )
        ax_peak.loglog(stiffnesses, peaks, "o-", label=label)
    ax_peak.axhline(15.0, color="k", lw=0.8, ls="--", label="spasm torque")
    ax_peak.set_xlabel("elbow stiffness [N·m/rad]")
    ax_peak.set_ylabel("peak elbow interaction torque [N·m]")
    ax_peak.set_title("15 N·m elbow spasm during passive ROM")
    ax_peak.legend()
    ax_time.set_xlabel("time [s]")
    ax_time.set_ylabel("elbow interaction torque [N·m]")
    ax_time.set_ylim(-30.0, 30.0)
    ax_time.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(OUT / "spasm_compliance.png", dpi=120)
    print(f"plot: {OUT / 'spasm_compliance.png'}")


if __name__ == "__main__":
    main()
