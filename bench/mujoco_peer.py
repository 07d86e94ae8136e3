"""A MuJoCo peer that does the simulator's work: the same glue, MuJoCo for the links.

:class:`MujocoSimulator` is :class:`exo_vsa.sim.Simulator` with one method replaced: the links'
integration. Everything else is the same code in the same tick: the task and its target, the
allocator (OSQP) at its rate, the patient, the rendered damping, the range-of-motion stops and
the actuator and controller kernels (``exo_vsa.sim.kernel.control`` / ``advance``), on the same
fitted exoskeleton + arm URDF (the arm welded: MuJoCo loads one URDF; our compliant cuffs
couple two chains, so both sides run with ``cuffs=False``).

How the springs are modelled, as a MuJoCo user would: each actuator's series spring is a
generalised force on its joint (``qfrc_applied``), evaluated by the actuator kernel at the
start of the step (explicit), with the patient, stop and external torques beside it; MuJoCo
steps the links with its default integrator (semi-implicit Euler) at the same 1 ms. The
motors' side advances by the same kernel as ours, under that explicit spring torque. Ours
solves the springs implicitly (midpoint) with Pinocchio's ``aba`` twice and
``computeMinverse``.

Run alone: ``.venv/bin/python bench/mujoco_peer.py`` (needs ``pip install mujoco``).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from exo_vsa.robot import load_exoskeleton
from exo_vsa.sim import SimSettings, Simulator
from exo_vsa.sim import kernel as sim_kernel
from exo_vsa.tasks import TASKS


class MujocoSimulator(Simulator):
    """The simulator with MuJoCo stepping the links (module docstring); welded arm only."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        import mujoco

        super().__init__(*args, **kwargs)
        if self.coupling is not None:
            raise ValueError("the MuJoCo peer runs the welded arm (SimSettings(cuffs=False))")
        self._mujoco = mujoco
        self.mj_model = mujoco.MjModel.from_xml_string(self.exo.urdf_xml)
        self.mj_model.opt.timestep = self.dt
        # the same physics as ours: no MuJoCo contacts or joint limits (our kernel's
        # range-of-motion stops act instead); the URDF has no collision or dynamics elements
        self.mj_model.opt.disableflags |= (
            mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_LIMIT
        )
        self.mj_data = mujoco.MjData(self.mj_model)
        self.mj_data.qpos[:] = self._q
        self.mj_data.qvel[:] = self._v
        mujoco.mj_forward(self.mj_model, self.mj_data)
        self._applied = np.zeros(self.model.nv)

    def _integrate(self, t: float, row: int) -> None:
        """Explicit springs as generalised forces, one ``mj_step``, the actuators advanced."""
        joints, data = self.joints, self.mj_data
        applied = self._applied
        applied[:] = self._tau
        if self.settings.actuators:
            springs = joints["torque"]  # the kernel's spring torque at t (explicit)
            joints["spring"] = springs
            applied[joints["v_index"]] += springs
        data.qfrc_applied[:] = applied
        self._v_mid[:] = self._v  # explicit: the actuators see the start's link rate
        self._mujoco.mj_step(self.mj_model, data)
        diverged = sim_kernel.advance(
            self.bank.arrays,
            self.joints,
            self.links,
            data.qacc,
            self.kernel_settings,
            t,
            self.recorder.rows,
            row,
        )
        self._q[:] = data.qpos  # MuJoCo's state is the truth
        self._v[:] = data.qvel
        if diverged >= 0:
            self._diverged(diverged, t + self.dt)


def compare(task_id: str = "assist-reaching", duration: float = 5.0) -> dict[str, float]:
    """Our welded simulator and the peer on the same task, side by side in one run (medians
    and means of the tick [us]), and each one's accuracy against its own 8x smaller step over
    the first second (RMS joint-angle difference [rad])."""
    exo = load_exoskeleton()

    def run(cls: type[Simulator], seconds: float, dt: float = 1e-3) -> Any:
        settings = SimSettings(progress=False, cuffs=False, dt=dt)
        sim = cls(exo, TASKS[task_id](), settings=settings, duration=seconds)
        return sim.run(seconds)

    run(MujocoSimulator, 0.05)  # compile and warm both paths
    run(Simulator, 0.05)
    ours, peer = [], []
    for _ in range(2):  # interleaved: the same machine state for both
        ours.append(run(Simulator, duration).tick_time[1:])
        peer.append(run(MujocoSimulator, duration).tick_time[1:])
    ours_ticks, peer_ticks = np.concatenate(ours), np.concatenate(peer)
    errors = {}
    for name, cls in (("ours", Simulator), ("mujoco", MujocoSimulator)):
        coarse = run(cls, 1.0)
        fine = run(cls, 1.0, dt=1.25e-4)
        samples = fine.q[::8][: coarse.q.shape[0]]
        errors[name] = float(np.sqrt(np.mean((coarse.q[: samples.shape[0]] - samples) ** 2)))
    return {
        "median_us": float(np.median(ours_ticks) * 1e6),
        "mean_us": float(np.mean(ours_ticks) * 1e6),
        "mujoco_same_work_us": float(np.median(peer_ticks) * 1e6),
        "mujoco_same_work_mean_us": float(np.mean(peer_ticks) * 1e6),
        "ours_over_mujoco": float(np.median(peer_ticks) / np.median(ours_ticks)),
        "ours_step_error_rad": errors["ours"],
        "mujoco_step_error_rad": errors["mujoco"],
    }


if __name__ == "__main__":
    start = time.perf_counter()
    result = compare()
    print(
        f"welded arm, assist-reaching: ours median {result['median_us']:.1f} us, MuJoCo peer "
        f"(same work) {result['mujoco_same_work_us']:.1f} us: ours "
        f"{result['ours_over_mujoco']:.2f}x as fast; RMS joint error against an 8x smaller "
        f"step: ours {result['ours_step_error_rad']:.2e} rad, peer "
        f"{result['mujoco_step_error_rad']:.2e} rad ({time.perf_counter() - start:.0f} s)"
    )
