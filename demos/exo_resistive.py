"""A nearly healthy patient flexes shoulder and elbow against a rendered spring-damper resistance.

Runs the ``resistive`` task with its default patient and writes log.npz + metrics.json.
"""

from pathlib import Path

from exo_vsa.robot import load_exoskeleton
from exo_vsa.sim import simulate
from exo_vsa.tasks import ResistiveTask

OUT = Path("out") / "demos" / "resistive"


def main() -> None:
    exo = load_exoskeleton()  # default patient: 1.75 m, 75 kg
    task = ResistiveTask()
    log = simulate(exo, task, task.default_duration, out_dir=OUT)  # [s]
    for name, value in log.metrics.items():
        print(f"{name}: {value}")
    print(f"output: {OUT}/")


if __name__ == "__main__":
    main()
