"""A Gymnasium environment: learn the impedance a task asks the allocator for.

``ExoEnv(task="assist-reaching")`` wraps a :class:`~exo_vsa.sim.Simulator` on the packaged
exoskeleton. The task runs as usual (its reference, its feed-forward, its patient); the agent
sets the Cartesian stiffness the task's :class:`~exo_vsa.allocation.ImpedanceTarget` asks for at
the hand, and the allocator renders it through the DSO-VSAs.

- **Step**: one allocator period (``1 / SimSettings.allocator_rate``, 10 ms at the default
  100 Hz): the new target is solved on the step's first tick and held for the others.
- **Action** ``a`` in ``[-1, 1]^3``: the diagonal of the hand stiffness in the world axes (x
  forward, y medial, z up), log-scaled between ``stiffness_range`` (default 50 to 2000 N/m):
  :math:`K_i = K_{min} (K_{max}/K_{min})^{(a_i + 1)/2}` (so ``a = 0`` is their geometric mean,
  316 N/m). The target's other terms (feed-forward torque, wrench) stay the task's.
- **Observation** (float32, :attr:`ExoEnv.observation_names`): the actuated joints' angles [rad]
  and rates [rad/s], the interaction torques the exoskeleton applies to the arm on the step's
  last tick [N·m] (zero after a reset), the task's joint reference [rad], the hand position and
  the task's hand reference [m] (a reference the task does not give reads as the current
  value). Clipped to the bounds of :data:`OBSERVATION_BOUNDS`.
- **Reward**: :math:`r = -e / e_0 - w \\, \\tau_{rms} / \\tau_0`, ``e`` the task's tracking error
  at the step's end (hand distance to the hand reference [m]; the joint RMS error [rad] for a
  task without one), ``tau_rms`` the RMS over the step's ticks and the joints of the interaction
  torque [N·m]; ``e_0 = error_scale`` (default 1 cm, or 0.1 rad), ``tau_0 = torque_scale``
  (default 10 N·m), ``w = interaction_weight`` (default 1: a 1 cm error costs as much as 10 N·m
  RMS of interaction torque).
- **Termination** (there is no safety supervisor yet; these are its stand-ins): a
  :class:`~exo_vsa.exceptions.SimulationError` (a divergence), or an interaction torque beyond
  ``max_interaction_torque`` (default 40 N·m) on any joint; either ends the episode with reward
  ``-terminal_penalty``. **Truncation** at ``duration`` (default 2 s, 200 steps).
- **Resets**: ``reset(seed=...)`` draws a patient: one of ``bodies`` (body sizes, default
  three from 1.60 m / 60 kg to 1.90 m / 90 kg; each model is loaded once and kept) and an
  impairment uniform in ``impairment_range`` (default 0.2 to 0.8); ``options={"body": i,
  "impairment": x}`` chooses them. ``info`` names the patient.
- ``gymnasium.make("exo_vsa/Exo-v0", task="assist-reaching")`` builds it too (:data:`ENV_ID`).

Needs the ``gym`` extra (``pip install 'exo_vsa[gym]'``); importing this module without it
raises :class:`~exo_vsa.exceptions.MissingExtraError`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from exo_vsa.allocation import ImpedanceTarget
from exo_vsa.exceptions import MissingExtraError, ParameterError, SimulationError
from exo_vsa.robot import Anthropometry, load_exoskeleton
from exo_vsa.sim import SimSettings, Simulator
from exo_vsa.sim.metrics import interaction_torques
from exo_vsa.study import task_options
from exo_vsa.tasks import TASKS, Task

try:
    import gymnasium
    from gymnasium import spaces
except ImportError as _error:  # pragma: no cover - the gym extra is part of make test
    raise MissingExtraError("gymnasium", "gym", "exo_vsa.gym.ExoEnv") from _error

#: Default patients' body sizes: a short light, a 50th-percentile and a tall heavy adult.
BODIES = (
    Anthropometry(height=1.60, mass=60.0),
    Anthropometry(height=1.75, mass=75.0),
    Anthropometry(height=1.90, mass=90.0),
)
#: Bound of each observation group (a symmetric box): angles [rad], rates [rad/s], torques
#: [N·m], hand positions [m].
OBSERVATION_BOUNDS = {"angle": math.pi, "rate": 20.0, "torque": 200.0, "position": 2.0}


class StiffnessAction(Task):
    """Mixin put before a task's class: its target with the agent's hand stiffness.

    Attributes:
        action_stiffness: The Cartesian stiffness the target asks for [N/m], 3x3.
    """

    action_stiffness: np.ndarray

    def target(self, t: float, q: np.ndarray, v: np.ndarray) -> ImpedanceTarget:
        base = super().target(t, q, v)  # type: ignore[safe-super]
        key = (id(base), self.action_stiffness.tobytes())
        cached = getattr(self, "_action_cache", None)
        if cached is not None and cached[0] == key:
            return cached[1]  # type: ignore[no-any-return]
        target = dataclasses.replace(base, cartesian_stiffness=self.action_stiffness)
        self._action_cache = (key, target)
        return target


def action_task(name: str, **options: Any) -> StiffnessAction:
    """Task ``name`` (an id of :data:`~exo_vsa.tasks.TASKS`) whose target's hand stiffness is
    :attr:`StiffnessAction.action_stiffness`."""
    if name not in TASKS:
        raise ParameterError("task", name, f"one of {sorted(TASKS)}")
    cls = TASKS[name]
    actuated = type(f"Actuated{cls.__name__}", (StiffnessAction, cls), {})
    task: StiffnessAction = actuated(**options)
    task.action_stiffness = np.zeros((3, 3))
    return task


class ExoEnv(gymnasium.Env):  # type: ignore[misc]
    """The exoskeleton as a Gymnasium environment (module docstring: spaces, reward, ends).

    Args:
        task: Task id (:data:`~exo_vsa.tasks.TASKS`), e.g. ``"assist-reaching"``.
        duration: Episode length [s] (truncation).
        bodies: Body sizes a reset draws from.
        impairment_range: ``(low, high)`` of the drawn impairment [0, 1] (tasks that take one).
        stiffness_range: ``(K_min, K_max)`` of the action's hand stiffness [N/m], > 0.
        error_scale: ``e_0`` [m] (hand) or [rad] (joints); default 0.01 m, 0.1 rad.
        torque_scale: ``tau_0`` [N·m].
        interaction_weight: ``w`` [-].
        max_interaction_torque: Safety stop on any joint's interaction torque [N·m].
        terminal_penalty: Reward of a step that ends the episode on a stop [-].
        settings: Simulator settings (its ``allocator_rate`` sets the step).
    """

    metadata = {"render_modes": []}  # noqa: RUF012 - gymnasium's own declaration

    def __init__(
        self,
        task: str = "assist-reaching",
        duration: float = 2.0,
        bodies: tuple[Anthropometry, ...] = BODIES,
        impairment_range: tuple[float, float] = (0.2, 0.8),
        stiffness_range: tuple[float, float] = (50.0, 2000.0),
        error_scale: float | None = None,
        torque_scale: float = 10.0,
        interaction_weight: float = 1.0,
        max_interaction_torque: float = 40.0,
        terminal_penalty: float = 100.0,
        settings: SimSettings | None = None,
    ) -> None:
        if task not in TASKS:
            raise ParameterError("task", task, f"one of {sorted(TASKS)}")
        if not (math.isfinite(duration) and duration > 0.0):
            raise ParameterError("duration", duration, "a finite value > 0 [s]")
        if not bodies:
            raise ParameterError("bodies", bodies, "one or more Anthropometry")
        low, high = impairment_range
        if not 0.0 <= low <= high <= 1.0:
            raise ParameterError("impairment_range", impairment_range, "0 <= low <= high <= 1")
        k_min, k_max = stiffness_range
        if not 0.0 < k_min < k_max < math.inf:
            raise ParameterError("stiffness_range", stiffness_range, "0 < K_min < K_max [N/m]")
        for name, value in (
            ("torque_scale", torque_scale),
            ("max_interaction_torque", max_interaction_torque),
        ):
            if not (math.isfinite(value) and value > 0.0):
                raise ParameterError(name, value, "a finite value > 0")
        if not (math.isfinite(interaction_weight) and interaction_weight >= 0.0):
            raise ParameterError("interaction_weight", interaction_weight, "a finite value >= 0")
        self.task_name, self.duration, self.bodies = task, duration, tuple(bodies)
        self.impairment_range, self.stiffness_range = (low, high), (k_min, k_max)
        self.error_scale = error_scale
        self.torque_scale, self.interaction_weight = torque_scale, interaction_weight
        self.max_interaction_torque, self.terminal_penalty = (
            max_interaction_torque,
            terminal_penalty,
        )
        self.settings = dataclasses.replace(settings or SimSettings(), progress=False)
        self._models: dict[Anthropometry, Any] = {}
        exo = self._model(self.bodies[0])
        self.n = n = len(exo.joint_names)
        joints = list(exo.joint_names)
        groups = [
            ("q", "angle", joints, "rad"),
            ("v", "rate", joints, "rad_per_s"),
            ("interaction_torque", "torque", joints, "Nm"),
            ("q_ref", "angle", joints, "rad"),
            ("hand", "position", list("xyz"), "m"),
            ("hand_ref", "position", list("xyz"), "m"),
        ]
        #: Name of every observation entry (``<signal>_<joint or axis>_<unit>``).
        self.observation_names = [
            f"{s}_{label}_{unit}" for s, _, ls, unit in groups for label in ls
        ]
        bound = np.concatenate([[OBSERVATION_BOUNDS[g]] * len(ls) for _, g, ls, _ in groups])
        self.observation_space = spaces.Box(-bound.astype(np.float32), bound.astype(np.float32))
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        self._bound = bound.astype(np.float32)
        self.sim: Simulator | None = None
        self.task: StiffnessAction | None = None
        self._obs = np.zeros(4 * n + 6, dtype=np.float32)
        self.patient: dict[str, float] = {}

    # ------------------------------------------------------------------------------ helpers
    def _model(self, body: Anthropometry) -> Any:
        if body not in self._models:
            self._models[body] = load_exoskeleton(anthropometry=body)
        return self._models[body]

    def stiffness_of(self, action: Any) -> np.ndarray:
        """The hand stiffness diagonal [N/m] of ``action`` (clipped to [-1, 1])."""
        a = np.clip(np.asarray(action, dtype=float).reshape(3), -1.0, 1.0)
        k_min, k_max = self.stiffness_range
        return k_min * (k_max / k_min) ** ((a + 1.0) / 2.0)  # type: ignore[no-any-return]

    def action_of(self, stiffness: Any) -> np.ndarray:
        """The action whose hand stiffness diagonal is ``stiffness`` [N/m] (inverse map)."""
        k_min, k_max = self.stiffness_range
        k = np.clip(np.asarray(stiffness, dtype=float), k_min, k_max)
        return (2.0 * np.log(k / k_min) / np.log(k_max / k_min) - 1.0).astype(np.float32)

    def _running(self) -> tuple[Simulator, StiffnessAction]:
        if self.sim is None or self.task is None:
            raise ParameterError("reset", None, "a call to reset() first")
        return self.sim, self.task

    def _observe(self, interaction: np.ndarray) -> np.ndarray:
        sim, task = self._running()
        exo = sim.exo
        q = sim.q[list(exo.q_indices)]
        v = sim.v[list(exo.v_indices)]
        hand = exo.hand_position(sim.q)
        q_ref, hand_ref = task.reference(sim.t)
        q_ref = q if q_ref is None else np.asarray(q_ref, dtype=float)
        hand_ref = hand if hand_ref is None else np.asarray(hand_ref, dtype=float)
        obs = np.concatenate([q, v, interaction, q_ref, hand, hand_ref]).astype(np.float32)
        return np.clip(np.nan_to_num(obs), -self._bound, self._bound)

    def tracking_error(self) -> float:
        """The task's tracking error now: hand distance to its reference [m], or the joint RMS
        error [rad] for a task without a hand reference (0 without either)."""
        sim, task = self._running()
        q_ref, hand_ref = task.reference(sim.t)
        if hand_ref is not None:
            return float(np.linalg.norm(sim.exo.hand_position(sim.q) - hand_ref))
        if q_ref is not None:
            q = sim.q[list(sim.exo.q_indices)]
            return float(np.sqrt(np.mean((q - q_ref) ** 2)))
        return 0.0

    def _error_scale(self) -> float:
        if self.error_scale is not None:
            return self.error_scale
        _, task = self._running()
        return 0.01 if task.reference(0.0)[1] is not None else 0.1

    # ------------------------------------------------------------------------------ the API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode with a drawn (or chosen, ``options``) patient."""
        super().reset(seed=seed)
        options = options or {}
        rng = self.np_random
        index = int(options.get("body", rng.integers(len(self.bodies))))
        low, high = self.impairment_range
        impairment = float(options.get("impairment", rng.uniform(low, high)))
        body = self.bodies[index]
        kwargs = {}
        if "impairment" in task_options(TASKS[self.task_name]):
            kwargs["impairment"] = impairment
        self.task = task = action_task(self.task_name, **kwargs)
        task.action_stiffness = np.diag(self.stiffness_of(np.zeros(3)))
        self.sim = Simulator(
            self._model(body), task, settings=self.settings, duration=self.duration
        )
        self.patient = {"height_m": body.height, "mass_kg": body.mass, "impairment": impairment}
        self._obs = self._observe(np.zeros(self.n))
        return self._obs.copy(), {"patient": dict(self.patient), "t": 0.0}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One allocator period with the hand stiffness of ``action``."""
        sim, task = self._running()
        stiffness = self.stiffness_of(action)
        task.action_stiffness = np.diag(stiffness)
        first = sim.tick
        info: dict[str, Any] = {"stiffness_N_per_m": stiffness.tolist()}
        try:
            for _ in range(sim.allocate_every):
                sim.step()
        except SimulationError as error:
            info.update(t=sim.t, stop=f"simulation error: {error}")
            return self._obs.copy(), -self.terminal_penalty, True, False, info
        columns = sim.recorder.columns
        rows = slice(first, sim.tick)
        if sim.cuffs is not None:  # the cuffs' torque on the arm's joints (issue 14)
            interaction = columns["cuff_joint_torque"][rows]
        else:
            applied = columns["patient_torque"][rows] + columns["external_torque"][rows]
            interaction = interaction_torques(
                sim.exo, columns["q"][rows], columns["v"][rows], columns["a"][rows], applied
            )
        interaction = np.nan_to_num(interaction)  # no arm attached: no interaction
        rms = float(np.sqrt(np.mean(interaction**2)))
        tracking = self.tracking_error()
        self._obs = self._observe(interaction[-1])
        info.update(t=sim.t, tracking_error=tracking, interaction_torque_rms_Nm=rms)
        peak = float(np.abs(interaction).max())
        if peak > self.max_interaction_torque:
            info["stop"] = f"interaction torque {peak:.1f} N·m > {self.max_interaction_torque} N·m"
            return self._obs.copy(), -self.terminal_penalty, True, False, info
        reward = -tracking / self._error_scale() - self.interaction_weight * rms / self.torque_scale
        truncated = sim.t >= self.duration - 0.5 * sim.dt
        return self._obs.copy(), float(reward), False, bool(truncated), info


#: The id ``gymnasium.make`` knows the environment by (keyword arguments pass through).
ENV_ID = "exo_vsa/Exo-v0"
if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="exo_vsa.gym:ExoEnv")


__all__ = ["BODIES", "ENV_ID", "OBSERVATION_BOUNDS", "ExoEnv", "StiffnessAction", "action_task"]
