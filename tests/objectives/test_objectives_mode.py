"""``score_on="mode"``: the surrogate is fitted and scored on the policy's mode."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

from sadrl import SurrogateDeception
from sadrl.errors import InvalidParameterError

TABLE = np.array([2, 0, 3, 1])


class FourStates(gym.Env):
    """One of four states at random each step, shown one-hot; 200 steps an episode."""

    observation_space = spaces.Box(0.0, 1.0, (4,), np.float32)
    action_space = spaces.Discrete(4)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self._obs(), {}

    def _obs(self):
        self.state = int(self.np_random.integers(4))
        return np.eye(4, dtype=np.float32)[self.state]

    def step(self, action):
        self.t += 1
        return self._obs(), 0.0, False, self.t >= 200, {}


def _mode(observations):
    return TABLE[np.asarray(observations).argmax(axis=1)]


def _episode(score_on):
    env = SurrogateDeception(FourStates(), lam=0.0, reward="additive", score_on=score_on, seed=0)
    env.set_mode_policy(_mode)
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    done = False
    while not done:  # the taken actions are uniform whatever the state
        *_, terminated, truncated, info = env.step(int(rng.integers(4)))
        done = terminated or truncated
    return info["sadrl"]


def test_the_mode_of_a_table_is_predicted_and_uniform_taken_actions_are_not():
    on_mode, on_taken = _episode("mode"), _episode("taken")
    assert on_mode["surrogate_accuracy"] == pytest.approx(1.0)
    assert on_taken["surrogate_accuracy"] < 0.45  # chance is 0.25
    assert 0.1 < on_mode["mode_agreement"] < 0.4
    # the entropy is that of the actions taken, whatever the surrogate saw
    assert on_mode["action_entropy"] == pytest.approx(on_taken["action_entropy"])


def test_score_on_mode_without_a_mode_policy_is_a_one_line_error():
    env = SurrogateDeception(FourStates(), lam=0.0, reward="additive", score_on="mode")
    env.reset(seed=0)
    with pytest.raises(InvalidParameterError, match="set_mode_policy"):
        for _ in range(200):
            env.step(0)


def test_training_hands_the_model_s_mode_to_the_wrapper(tmp_path):
    import pandas as pd

    from sadrl.training.config import TrainConfig
    from sadrl.training.run import train

    config = TrainConfig.from_flat(
        env="sadrl/DecoyGridWorld-v0",
        algo="dqn",
        reward="additive",
        lam=0.5,
        score_on="mode",
        timesteps=600,
        vec_env="native",
        n_envs=4,
        seed=0,
        algo_kwargs={"learning_starts": 100},
    )
    train(config, tmp_path / "run")
    episodes = pd.read_parquet(tmp_path / "run" / "episodes.parquet")
    assert episodes["mode_agreement"].between(0, 1).all()
    assert len(episodes) > 5
