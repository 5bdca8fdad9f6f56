"""``info-reg``: the KL is 0 for a policy that ignores the goal and > 0 for one that reads
it; the goal swap shows what the env would; InfoRegPPO trains with the term."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import sadrl  # noqa: F401
from sadrl.envs.grid_goals import grid_goal_swap
from sadrl.errors import InvalidParameterError
from sadrl.objectives import info_reg_kl


def test_kl_is_zero_for_a_goal_blind_policy_and_positive_for_one_that_reads_the_goal():
    probs = np.array([[0.7, 0.1, 0.1, 0.1], [0.25, 0.25, 0.25, 0.25]])
    blind = np.stack([probs, probs, probs], axis=1)  # the same under every candidate
    assert info_reg_kl(probs, blind) == pytest.approx([0.0, 0.0])
    reads = np.stack([probs, probs[:, ::-1], np.full_like(probs, 0.25)], axis=1)
    kl = info_reg_kl(probs, reads)
    assert (kl[0] > 0.05) and kl[1] == pytest.approx(0.0)
    # hand computation of the first row
    q = reads[0].mean(axis=0)
    assert kl[0] == pytest.approx(float((probs[0] * np.log(probs[0] / q)).sum()))


def test_the_torch_kl_matches_the_numpy_one():
    import torch as th

    from sadrl.training.info_reg import goal_kl

    rng = np.random.default_rng(0)
    p = rng.dirichlet(np.ones(4), size=(5, 3))
    torch_kl = goal_kl([th.as_tensor(p[:, j]) for j in range(3)]).numpy()
    assert torch_kl == pytest.approx(info_reg_kl(p[:, 0], p), abs=1e-6)


def _stepped_env():
    env = gym.make("sadrl/DecoyGridWorld-v0")
    env.reset(seed=4)
    rng = np.random.default_rng(0)
    for _ in range(6):
        obs, *_ = env.step(int(rng.integers(4)))
    return env.unwrapped, obs


def test_the_goal_swap_is_the_observation_the_env_would_give():
    for k in range(2):
        u, obs = _stepped_env()
        swapped = grid_goal_swap(obs[None], k, u.params)[0]
        decoys = list(u.decoys)
        u.goal, decoys[k] = decoys[k], u.goal  # decoy k made the real goal
        u.decoys = tuple(decoys)
        assert swapped == pytest.approx(u._obs())
        assert not np.allclose(swapped, obs)


def test_info_reg_ppo_trains_with_the_term_and_is_ppo_outside_it(tmp_path):
    from stable_baselines3 import PPO

    from sadrl.training.config import TrainConfig
    from sadrl.training.run import train

    config = TrainConfig.from_flat(
        env="sadrl/DecoyGridWorld-v0",
        algo="ppo",
        reward="additive",
        lam=0.0,
        objective="info-reg",
        beta=0.5,
        timesteps=256,
        seed=0,
        algo_kwargs={"n_steps": 128, "batch_size": 64, "n_epochs": 1},
    )
    train(config, tmp_path / "run")
    model = PPO.load(tmp_path / "run" / "model.zip")
    assert "evaluate_actions" not in vars(model.policy)
    assert model.ent_coef == 0.0


def test_info_reg_is_ppo_only():
    from sadrl.training.config import TrainConfig

    with pytest.raises(InvalidParameterError, match="PPO only"):
        TrainConfig.from_flat(env="sadrl/DecoyGridWorld-v0", algo="dqn", objective="info-reg")


def _trained(cls, **extra):
    import torch as th
    from stable_baselines3.common.vec_env import VecMonitor

    from sadrl.envs.grid_world_vec import AdversarialGridWorldVecEnv

    venv = VecMonitor(AdversarialGridWorldVecEnv(4, seed=0, decoys=2))
    model = cls("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=2, seed=0, **extra)
    model.learn(256)
    return th.nn.utils.parameters_to_vector(model.policy.parameters()).detach().numpy()


def test_with_beta_zero_info_reg_ppo_is_ppo_bit_for_bit_and_with_beta_it_is_not():
    from stable_baselines3 import PPO

    from sadrl.training.info_reg import InfoRegPPO

    plain = _trained(PPO, ent_coef=0.01)
    assert np.array_equal(_trained(InfoRegPPO, ent_coef=0.01, info_reg_beta=0.0), plain)
    assert not np.allclose(_trained(InfoRegPPO, ent_coef=0.01, info_reg_beta=1.0), plain)
