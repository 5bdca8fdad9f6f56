"""The scripted navigators' returns: a hand-computed stall and greedy path."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import sadrl  # noqa: F401  (registers the environments)
from sadrl.experiments.agw.references import reference_episodes, reference_returns


def test_reference_returns_match_a_hand_computed_stall_and_greedy_path():
    # an open grid (no observer): the greedy path takes exactly the Manhattan distance d,
    # so at λ = 0 equation 1 pays H - d; the stall never moves, times out at H with
    # A = 1 (one action), so equation 1 pays 0 at every λ and task-timed pays -100 λ
    frame = reference_episodes(12, env_kwargs={"observer_p": 0.0})
    env = gym.make("sadrl/AdversarialGridWorld-v0")
    distances = []
    for k in range(12):
        env.reset(seed=1_000_000 + k)
        gx, gy = env.unwrapped.goal
        distances.append(gx + gy)
    table = reference_returns((0.0, 0.5, 1.0), frame=frame).set_index(["policy", "lam"])
    greedy = table.loc[("greedy path", 0.0)]
    assert greedy["goal_rate"] == 1.0
    assert greedy["return"] == pytest.approx(100 - np.mean(distances))
    for lam in (0.0, 0.5, 1.0):
        stall = table.loc[("stall", lam)]
        assert stall["goal_rate"] == 0.0 and stall["accuracy"] == 1.0
        assert stall["return"] == 0.0
    timed = reference_returns((0.5,), reward="task-timed", frame=frame).set_index("policy")
    assert timed.loc["stall", "return"] == pytest.approx(-50.0)
    assert table["goal_rate_lo"].min() >= 0.0 and table["goal_rate_hi"].max() <= 1.0
