"""Damped least-squares hand IK on the real exoskeleton model."""

import numpy as np
import pytest

from exo_vsa.robot import load_exoskeleton
from exo_vsa.tasks.ik import IKError, hand_path_ik, solve_hand_ik


@pytest.fixture(scope="module")
def exo():
    return load_exoskeleton()


def test_ik_reaches_targets_to_micrometre(exo):
    """IK places the hand within 1e-6 m of reachable targets, inside the joint limits."""
    rng = np.random.default_rng(0)
    q_neutral = exo.neutral()
    for _ in range(10):
        q_true = np.clip(q_neutral + rng.uniform(-0.4, 0.4, 4), exo.lower + 0.05, exo.upper - 0.05)
        target = exo.hand_position(q_true)
        q = solve_hand_ik(exo, target, q_neutral)
        assert np.linalg.norm(exo.hand_position(q) - target) < 1e-6
        assert np.all(q >= exo.lower) and np.all(q <= exo.upper)


def test_ik_out_of_reach_raises(exo):
    """A target beyond the arm's reach raises IKError with the remaining distance."""
    with pytest.raises(IKError) as info:
        solve_hand_ik(exo, np.array([2.0, 0.0, 0.0]), exo.neutral(), max_iterations=50)
    assert info.value.error > 1.0


def test_hand_path_ik_is_continuous(exo):
    """A 1 mm-spaced hand line gives joint steps of the same small order (one IK branch)."""
    start = exo.hand_position(exo.neutral())
    path = start + np.linspace(0.0, 0.1, 101)[:, None] * np.array([0.0, 1.0, 0.0])
    q = hand_path_ik(exo, path, exo.neutral())
    assert np.abs(np.diff(q, axis=0)).max() < 0.02
    reached = np.array([exo.hand_position(row) for row in q])
    assert np.abs(reached - path).max() < 1e-6
