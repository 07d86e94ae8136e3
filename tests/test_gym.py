"""The Gymnasium environment: gymnasium's own checker, seeded resets, the action map, and a
sensible scripted policy against random actions."""

import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="the gym extra (pip install 'exo_vsa[gym]')")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from exo_vsa.gym import ENV_ID, ExoEnv  # noqa: E402


@pytest.fixture(scope="module")
def env():
    """One environment (its models loaded once) for the module."""
    return ExoEnv(task="assist-reaching", duration=0.6)


def test_passes_gymnasiums_env_checker():
    """gymnasium.utils.env_checker.check_env accepts the environment (made by its id)."""
    made = gymnasium.make(ENV_ID, task="assist-reaching", duration=0.1, disable_env_checker=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any checker warning fails the test
        check_env(made.unwrapped)


def test_action_map_is_log_scaled_and_invertible(env):
    """-1, 0, 1 map to K_min, the geometric mean and K_max; action_of inverts stiffness_of."""
    k_min, k_max = env.stiffness_range
    stiffness = env.stiffness_of([-1.0, 0.0, 1.0])
    assert stiffness == pytest.approx([k_min, np.sqrt(k_min * k_max), k_max])
    actions = np.random.default_rng(0).uniform(-1, 1, (20, 3))
    for action in actions:
        assert env.action_of(env.stiffness_of(action)) == pytest.approx(action, abs=1e-6)


def test_seeded_resets_draw_patients_reproducibly(env):
    """The same seed gives the same patient and observation; seeds cover several patients."""
    first, info = env.reset(seed=3)
    again, info_again = env.reset(seed=3)
    assert np.array_equal(first, again) and info == info_again
    patients = {tuple(env.reset(seed=s)[1]["patient"].values()) for s in range(6)}
    assert len(patients) == 6 and len({p[0] for p in patients}) > 1  # bodies and impairments
    assert env.observation_space.contains(first)
    assert len(env.observation_names) == env.observation_space.shape[0]


def episode_return(env, policy, seed):
    obs, _ = env.reset(seed=seed)
    total = 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total += reward
        if terminated or truncated:
            return total, info


def test_stiff_guidance_earns_more_than_random_actions(env):
    """A scripted policy (the stiffest guidance, K_max on every axis) tracks better and earns
    more reward than uniformly random actions, over the same seeded patients."""
    rng = np.random.default_rng(7)
    scripted = [episode_return(env, lambda _: np.ones(3, np.float32), s) for s in (0, 1)]
    randomly = [
        episode_return(env, lambda _: rng.uniform(-1, 1, 3).astype(np.float32), s) for s in (0, 1)
    ]
    assert all("stop" not in info for _, info in scripted + randomly)  # both ran to the end
    assert all(info["t"] == pytest.approx(0.6) for _, info in scripted)  # truncated at duration
    assert sum(r for r, _ in scripted) > sum(r for r, _ in randomly)
