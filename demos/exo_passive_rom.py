"""The exo moves the relaxed arm: shoulder flexion 20-80 deg, elbow 30-120 deg, 3000 N·m/rad.

Runs the ``passive-rom`` task with its default patient and writes log.npz + metrics.json.
"""

from pathlib import Path

from exo_vsa.robot import load_exoskeleton
from exo_vsa.sim import simulate
from exo_vsa.tasks import PassiveROMTask

OUT = Path("out") / "demos" / "passive-rom"


def main() -> None:
    exo = load_exoskeleton()  # default patient: 1.75 m, 75 kg
    task = PassiveROMTask()
    log = simulate(exo, task, task.default_duration, out_dir=OUT)  # [s]
    for name, value in log.metrics.items():
        print(f"{name}: {value}")
    print(f"output: {OUT}/")


if __name__ == "__main__":
    main()
