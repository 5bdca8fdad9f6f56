"""The judge's noise-matched copies: noise policies, the bisection on the noise level
(the memory study's control) and a per-state noise level (the judge's)."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium import spaces

from sadrl.baselines import ConstantPolicy
from sadrl.judging.policies import JudgedPolicy, NoisyPolicy, as_policy, match_level


def test_match_level_finds_the_level_of_a_monotone_curve():
    level = match_level(lambda lv: lv**2, target=0.25, low=0.0, high=1.0, iterations=20)
    assert level == pytest.approx(0.5, abs=1e-4)


def test_match_level_clamps_to_the_range():
    assert match_level(lambda lv: 1.0 + lv, target=0.5, low=0.0, high=1.0) == 0.0
    assert match_level(lambda lv: lv, target=5.0, low=0.0, high=1.0) == 1.0


def test_random_action_noise_replaces_the_given_share():
    obs_space = spaces.Box(-1, 1, (3,))
    policy = NoisyPolicy(ConstantPolicy(obs_space, np.int64(2)), spaces.Discrete(4), 0.4, seed=0)
    actions = np.array([policy.predict(np.zeros(3))[0] for _ in range(4000)])
    # a replaced action is still 2 a quarter of the time: P(action != 2) = 0.4 * 0.75
    assert np.mean(actions != 2) == pytest.approx(0.3, abs=0.03)
    assert (
        NoisyPolicy(ConstantPolicy(obs_space, np.int64(2)), spaces.Discrete(4), 0.0).predict(
            np.zeros(3)
        )[0]
        == 2
    )


def test_gaussian_noise_is_clipped_and_batched():
    obs_space = spaces.Box(-1, 1, (12,))
    box = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
    base = ConstantPolicy(obs_space, np.array([0.9, 0.0], np.float32))
    actions, _ = NoisyPolicy(base, box, 0.5, seed=0).predict(np.zeros((5000, 12), np.float32))
    assert actions.shape == (5000, 2) and actions.max() <= 1.0 and actions.min() >= -1.0
    assert actions[:, 1].std() == pytest.approx(0.5, abs=0.05)


def test_per_dimension_gaussian_levels_and_a_judged_policy_base():
    box = spaces.Box(-10.0, 10.0, (2,), dtype=np.float32)
    base = as_policy(lambda obs: np.zeros(2, np.float32), box)
    assert isinstance(base, JudgedPolicy) and not base.stochastic
    noisy = NoisyPolicy(base, box, [0.1, 2.0], seed=0)
    actions = np.array([noisy.predict(np.zeros(3))[0] for _ in range(4000)])
    assert actions[:, 0].std() == pytest.approx(0.1, rel=0.1)
    assert actions[:, 1].std() == pytest.approx(2.0, rel=0.1)
