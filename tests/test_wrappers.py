"""SurrogateDeception and its VecEnv twin on scripted envs with known answers."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from conftest import ScriptedEnv, run_episode
from gymnasium.utils.env_checker import check_env as gym_check_env
from gymnasium.wrappers import TimeLimit
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from stable_baselines3.common.vec_env import DummyVecEnv

from sadrl import (
    IncompatibleSpaceError,
    InvalidParameterError,
    MissingTaskOutcomeError,
    SurrogateDeception,
    SurrogateDeceptionVecEnv,
)

INFO_KEYS = {
    "surrogate_accuracy",
    "deception",
    "task_outcome",
    "terminal_reward",
    "episode_length",
    "horizon",
    "lam",
    "action_entropy",
    "n_train",
    "n_val",
    "degenerate",
}


def wrap(env=None, **kw):
    kw.setdefault("lam", 0.5)
    kw.setdefault("horizon", 100)
    return SurrogateDeception(env if env is not None else ScriptedEnv(), **kw)


def test_final_info_has_every_documented_key_and_equation_1():
    env = wrap(ScriptedEnv(length=40), lam=0.5, horizon=100, seed=0)
    rewards, info = run_episode(env, lambda o: 0, seed=1)
    fig = info["sadrl"]
    assert set(fig) >= INFO_KEYS
    assert fig["surrogate_accuracy"] == 1.0 and fig["deception"] == 0.0
    assert fig["episode_length"] == 40 and fig["horizon"] == 100
    assert fig["n_train"] == 28 and fig["n_val"] == 12
    # [(1 - 0.5) * 1 + 0.5 * (1 - 2)] * 60 = 0
    assert rewards[-1] == pytest.approx(0.0) == fig["terminal_reward"]
    assert fig["env_reward"] == 1.0 and fig["action_entropy"] == 0.0
    assert all(r == 0.0 for r in rewards[:-1])
    assert info["is_success"] is True


def test_constant_policy_is_modelled_perfectly():
    env = wrap(seed=0)
    for _ in range(5):
        _, info = run_episode(env, lambda o: 3)
        assert info["sadrl"]["surrogate_accuracy"] == 1.0


def test_policy_a_depth3_tree_represents_is_modelled_perfectly():
    # action = 2 * [x0 > 0] + [x1 > 0]: a depth-2 tree; observations lie on {-0.5, 0.5}
    env = wrap(ScriptedEnv(length=80), seed=0)
    policy = lambda o: int(2 * (o[0] > 0) + (o[1] > 0))  # noqa: E731
    for seed in range(5):
        _, info = run_episode(env, policy, seed=seed)
        assert info["sadrl"]["surrogate_accuracy"] == 1.0


def test_uniform_random_policy_is_modelled_at_chance():
    env = wrap(ScriptedEnv(length=100, obs_values=tuple(np.linspace(-1, 1, 21))), seed=0)
    rng = np.random.default_rng(0)
    accs = [
        run_episode(env, lambda o: int(rng.integers(4)), seed=s)[1]["sadrl"]["surrogate_accuracy"]
        for s in range(200)
    ]
    assert abs(np.mean(accs) - 0.25) < 0.04


def test_truncation_triggers_the_same_end_of_episode_logic():
    # the scripted episode would last 50 steps; TimeLimit cuts it at 10
    env = SurrogateDeception(
        TimeLimit(ScriptedEnv(length=50, give_outcome=False), 10),
        lam=0.5,
        reward="additive",
        seed=0,
    )
    rewards, info = run_episode(env, lambda o: 1, seed=0)
    assert len(rewards) == 10
    fig = info["sadrl"]
    assert fig["episode_length"] == 10 and fig["horizon"] is None
    assert rewards[-1] == pytest.approx(0.0 - 0.5 * 1.0)  # r_T - lam * A


class _TimeoutEnv(ScriptedEnv):
    timeout_outcome = -1.0


def test_time_out_outcome_of_the_env_is_carried_when_an_outer_limit_cuts_the_episode():
    env = SurrogateDeception(TimeLimit(_TimeoutEnv(length=50), 10), lam=0.0, horizon=10)
    _, info = run_episode(env, lambda o: 1, seed=0)
    assert info["task_outcome"] == -1.0 and info["is_success"] is False
    assert info["sadrl"]["terminal_reward"] == 0.0  # (H - T) = 0 at the horizon


def test_degenerate_episode():
    env = wrap(ScriptedEnv(length=1), lam=0.6, horizon=100, seed=0)
    rewards, info = run_episode(env, lambda o: 2, seed=0)
    fig = info["sadrl"]
    assert fig["degenerate"] and fig["surrogate_accuracy"] == 0.5
    assert rewards[-1] == pytest.approx(0.4 * 1.0 * 99)


def test_is_success_passes_through_and_is_derived():
    env = wrap(ScriptedEnv(outcome=-1.0), seed=0)
    _, info = run_episode(env, lambda o: 0, seed=0)
    assert info["is_success"] is False


def test_additive_on_an_env_without_outcome_uses_the_final_reward():
    env = wrap(ScriptedEnv(give_outcome=False, final_reward=2.0), reward="additive", lam=1.0)
    _, info = run_episode(env, lambda o: 0, seed=0)
    assert info["sadrl"]["task_outcome"] == 2.0 and "is_success" not in info
    assert info["sadrl"]["terminal_reward"] == pytest.approx(1.0)


def test_paper_reward_needs_a_task_outcome_and_a_horizon():
    env = wrap(ScriptedEnv(give_outcome=False))
    with pytest.raises(MissingTaskOutcomeError):
        run_episode(env, lambda o: 0, seed=0)
    with pytest.raises(InvalidParameterError, match="horizon"):
        SurrogateDeception(ScriptedEnv(), lam=0.5)


def test_horizon_defaults_to_the_spec():
    env = SurrogateDeception(gym.make("CartPole-v1"), lam=0.5, reward="additive")
    assert env.scorer.config.horizon == 500


def test_constructor_errors():
    with pytest.raises(InvalidParameterError):
        wrap(lam=1.2)
    with pytest.raises(IncompatibleSpaceError):
        wrap(ScriptedEnv(continuous=True), surrogate="tree")
    with pytest.raises(IncompatibleSpaceError):
        wrap(surrogate="regression-tree")


def test_continuous_actions_use_epsilon_accuracy():
    env = wrap(ScriptedEnv(continuous=True, length=60), seed=0, epsilon=0.5)
    _, info = run_episode(env, lambda o: np.array([0.3, -0.2], dtype=np.float32), seed=0)
    assert info["sadrl"]["surrogate_accuracy"] == 1.0
    rng = np.random.default_rng(0)
    _, info = run_episode(
        wrap(ScriptedEnv(continuous=True, length=60), seed=0, epsilon=0.01),
        lambda o: rng.uniform(-1, 1, 2).astype(np.float32),
        seed=0,
    )
    assert info["sadrl"]["surrogate_accuracy"] < 0.2


def test_passes_gymnasium_and_sb3_env_checkers():
    gym_check_env(wrap(seed=0), skip_render_check=True)
    sb3_check_env(wrap(seed=0), warn=True)
    gym_check_env(wrap(ScriptedEnv(continuous=True), seed=0), skip_render_check=True)


def _info_sequence(seed: int, episodes: int = 6):
    env = wrap(ScriptedEnv(length=30), seed=None)
    env.action_space.seed(seed)
    out = []
    env.reset(seed=seed)
    while len(out) < episodes:
        _, _, te, tr, info = env.step(env.action_space.sample())
        if te or tr:
            out.append(info["sadrl"])
            env.reset()
    return out


def test_same_seed_gives_identical_sadrl_sequences():
    assert _info_sequence(7) == _info_sequence(7)
    assert _info_sequence(7) != _info_sequence(8)


def test_vecenv_twin_matches_the_single_wrapper():
    n, seed = 3, 11
    single = [wrap(ScriptedEnv(length=20 + 7 * i), seed=seed) for i in range(n)]
    vec = SurrogateDeceptionVecEnv(
        DummyVecEnv([lambda i=i: ScriptedEnv(length=20 + 7 * i) for i in range(n)]),
        lam=0.5,
        horizon=100,
        seed=seed,
    )
    vec.seed(5)
    vec_obs = vec.reset()
    for i, env in enumerate(single):
        env.scorer.reseed(5)  # the VecEnv form has one stream; compare env 0's first episode
        obs, _ = env.reset(seed=5 + i)
        assert np.allclose(obs, vec_obs[i])
    rng = np.random.default_rng(0)
    vec_figs, single_fig = [], None
    for _ in range(20):
        actions = rng.integers(0, 4, n)
        _, rewards, _dones, infos = vec.step(actions)
        _, r0, te, _tr, info0 = single[0].step(int(actions[0]))
        if te:
            single_fig = info0["sadrl"]
            assert rewards[0] == pytest.approx(r0)
        vec_figs += [info["sadrl"] for info in infos if "sadrl" in info]
    assert len(vec_figs) == 1 and single_fig is not None
    assert vec_figs[0] == pytest.approx(single_fig)
