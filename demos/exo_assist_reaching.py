"""Center-out reaches by a 50 % impaired patient; hand stiffness adapts to the error (Emken 2007).

Runs the ``assist-reaching`` task with its default patient and writes log.npz + metrics.json
and the stiffness history the task kept (``aan_stiffness.png``).
"""

from pathlib import Path

from exo_vsa.report import plot_aan_stiffness
from exo_vsa.robot import load_exoskeleton
from exo_vsa.sim import simulate
from exo_vsa.tasks import AssistReachingTask

OUT = Path("out") / "demos" / "assist-reaching"


def main() -> None:
    exo = load_exoskeleton()  # default patient: 1.75 m, 75 kg
    task = AssistReachingTask()
    log = simulate(exo, task, task.default_duration, out_dir=OUT)  # [s]
    plot_aan_stiffness(log, task, OUT)  # the K(t) the task kept, against the achieved one
    for name, value in log.metrics.items():
        print(f"{name}: {value}")
    print(f"output: {OUT}/")


if __name__ == "__main__":
    main()
