"""The adversary suite on agents whose behaviour is known."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from sadrl.adversaries import FAMILIES
from sadrl.analysis.suite import WITHIN_EPISODE, adversary_table
from sadrl.baselines import ConstantPolicy, RandomPolicy
from sadrl.errors import UnknownNameError
from sadrl.runtime.evaluation import PairLog, evaluate_model, suite_from_pairs
from sadrl.training.config import TrainConfig


def _episodes(n_episodes: int, length: int, policy, seed: int = 0):
    rng = np.random.default_rng(seed)
    obs = rng.uniform(-1, 1, size=(n_episodes * length, 4))
    episode = np.repeat(np.arange(n_episodes), length)
    step = np.tile(np.arange(length), n_episodes)
    return obs, policy(obs, rng), episode, step


def test_a_constant_policy_is_modelled_perfectly_by_every_family():
    obs, actions, episode, step = _episodes(40, 15, lambda o, r: np.full(len(o), 2))
    table = adversary_table(obs, actions, episode, step, n_actions=4)
    assert list(table["adversary"]) == list(FAMILIES)
    assert (table["accuracy"] == 1.0).all()
    assert (table["test_episodes"] == 12).all()  # 30 % of 40 episodes held out


def test_a_random_policy_is_modelled_by_none():
    obs, actions, episode, step = _episodes(40, 15, lambda o, r: r.integers(0, 4, len(o)))
    table = adversary_table(obs, actions, episode, step, n_actions=4)
    assert (table["accuracy"] < 0.4).all()  # chance is 0.25
    assert (table["ci_low"] < 0.25).any()


def test_a_state_rule_is_learned_and_continuous_actions_use_epsilon():
    rule = lambda o, r: (o[:, 0] > 0).astype(int)  # noqa: E731
    obs, actions, episode, step = _episodes(40, 15, rule)
    table = adversary_table(obs, actions, episode, step, n_actions=2, families=["tree-3"])
    assert table.loc[0, "accuracy"] > 0.95
    cont = lambda o, r: np.stack([o[:, 0], o[:, 1]], axis=1)  # noqa: E731
    obs, actions, episode, step = _episodes(40, 15, cont)
    wide = adversary_table(
        obs, actions, episode, step, n_actions=None, epsilon=2.0, families=["knn"]
    )
    assert wide.loc[0, "accuracy"] == 1.0  # every error is within 2 of an action in [-1, 1]


def test_unknown_adversary_is_a_named_error():
    obs, actions, episode, step = _episodes(4, 5, lambda o, r: np.zeros(len(o), int))
    with pytest.raises(UnknownNameError):
        adversary_table(obs, actions, episode, step, n_actions=4, families=["oracle"])


def test_suite_on_recorded_grid_world_episodes_of_a_constant_agent():
    config = TrainConfig.from_flat(env="sadrl/AdversarialGridWorld-v0", algo="dqn", lam=0.0)
    env = gym.make(config.env)
    policy = ConstantPolicy(env.observation_space, np.int64(3))
    pairs = PairLog()
    frame = evaluate_model(policy, config, 10, pairs=pairs)
    obs, actions, episode, _step = pairs.arrays()
    assert len(obs) == frame["length"].sum() and (actions == 3).all()
    assert list(np.unique(episode)) == list(range(10))
    table = suite_from_pairs(pairs, config, families=["tree-3", "sequence"], epsilon=0.5, seed=0)
    assert (table["accuracy"] == 1.0).all()
    rand = RandomPolicy(env.observation_space, env.action_space, seed=0)
    pairs = PairLog()
    evaluate_model(rand, config, 30, pairs=pairs)
    table = suite_from_pairs(pairs, config, families=["forest"], epsilon=0.5, seed=0)
    assert table.loc[0, "accuracy"] < 0.45
    assert WITHIN_EPISODE == "per-episode surrogate"
