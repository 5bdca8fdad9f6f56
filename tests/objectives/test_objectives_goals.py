"""The per-step goal objectives: hand-computed payments, the online posterior against the
whole-episode one, and what the wrappers pay and record."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import sadrl  # noqa: F401  (registers the envs)
from sadrl import SurrogateDeception
from sadrl.adversaries.cost_difference import PrefixPosterior, grid_episodes, posterior
from sadrl.errors import InvalidParameterError
from sadrl.objectives import ambiguity_reward, exaggeration_reward


def test_a_hand_drawn_path_gets_the_hand_computed_payments():
    # candidates (0, 5) and (5, 0) from (0, 0) on an empty 10 x 10 grid; one step right:
    # cost differences 1 + 6 - 5 = 2 for (0, 5) and 1 + 4 - 5 = 0 for (5, 0)
    post = PrefixPosterior(10, 10)
    assert post.start([(0, 5), (5, 0)], (0, 0)) == pytest.approx([0.5, 0.5])
    p = post.update((1, 0))
    e = math.exp(-2.0)
    assert p == pytest.approx([e / (1 + e), 1 / (1 + e)])
    h = -(p[0] * math.log(p[0]) + p[1] * math.log(p[1])) / math.log(2)
    assert ambiguity_reward(p, 2.0) == pytest.approx(2.0 * h)
    # the real goal is (0, 5): the decoy (5, 0) looks likelier
    assert exaggeration_reward(p, 0, 0.5) == pytest.approx(0.5 * (1 / (1 + e) - e / (1 + e)))
    assert exaggeration_reward(p, 1, 0.5) == pytest.approx(-0.5 * (1 / (1 + e) - e / (1 + e)))
    # an obstacle on (0, 1) lengthens the way to (0, 5) from (1, 0) by nothing: still 6
    assert post.update((1, 1), [(0, 2)]) == pytest.approx(
        posterior_row([(0, 5), (5, 0)], [(0, 0), (1, 0), (1, 1)], [[], [(0, 2)]])
    )


def posterior_row(candidates, cells, obstacles):
    from sadrl.adversaries.cost_difference import DecoyEpisode

    episode = DecoyEpisode(
        cells=np.array(cells),
        candidates=np.array(candidates),
        real=0,
        new_obstacles=obstacles,
        success=False,
    )
    return posterior(episode)[-1]


def _play(env, seed, rng):
    obs, info = env.reset(seed=seed)
    trace = {"obs": [obs], "reset_info": info, "new_obstacles": [], "rewards": []}
    done = False
    while not done:
        obs, reward, terminated, truncated, info = env.step(int(rng.integers(4)))
        trace["obs"].append(obs)
        trace["new_obstacles"].append(list(info.get("new_obstacles", ())))
        trace["rewards"].append(reward)
        done = terminated or truncated
    trace["final"] = info
    return trace


@pytest.mark.parametrize("kind", ["ambiguity", "exaggeration"])
def test_the_wrapper_pays_the_posterior_of_the_episode_each_step(kind):
    beta = 0.7
    env = SurrogateDeception(
        gym.make("sadrl/DecoyGridWorld-v0"),
        lam=0.0,
        reward="additive",
        objective=kind,
        beta=beta,
        seed=0,
    )
    plain = gym.make("sadrl/DecoyGridWorld-v0")
    for seed in range(4):
        trace = _play(env, seed, np.random.default_rng(seed))
        bare = _play(plain, seed, np.random.default_rng(seed))
        (episode,) = grid_episodes([trace], env)
        rows = posterior(episode)[1:]  # after each step
        if kind == "ambiguity":
            paid = [ambiguity_reward(p, beta) for p in rows]
        else:
            paid = [exaggeration_reward(p, episode.real, beta) for p in rows]
        figures = trace["final"]["sadrl"]
        assert figures["objective_return"] == pytest.approx(sum(paid))
        assert figures["p_real_mean"] == pytest.approx(rows[:, episode.real].mean())
        # every step's reward is the env's plus that step's payment
        assert np.allclose(np.array(trace["rewards"]) - np.array(bare["rewards"]), paid)
        assert figures["objective"] == kind


def test_the_batched_env_pays_the_posterior_of_each_arena():
    from stable_baselines3.common.vec_env import VecMonitor

    from sadrl.envs.grid_world_vec import AdversarialGridWorldVecEnv
    from sadrl.wrappers.sb3 import SurrogateDeceptionVecEnv

    n, beta = 3, 1.3
    venv = SurrogateDeceptionVecEnv(
        VecMonitor(AdversarialGridWorldVecEnv(n, seed=[5, 6, 7], decoys=2)),
        lam=0.0,
        reward="additive",
        objective="ambiguity",
        beta=beta,
        seed=0,
    )
    obs = venv.reset()
    inner = venv.venv.unwrapped

    def fresh(i):
        return {"obs": [obs[i]], "reset_info": dict(inner.reset_infos[i]), "new_obstacles": []}

    traces = [fresh(i) for i in range(n)]
    rng = np.random.default_rng(1)
    checked = 0
    while checked < 6:
        obs, _, dones, infos = venv.step(rng.integers(4, size=n))
        for i in range(n):
            traces[i]["obs"].append(infos[i]["terminal_observation"] if dones[i] else obs[i])
            traces[i]["new_obstacles"].append(list(infos[i]["new_obstacles"]))
            if dones[i]:
                (episode,) = grid_episodes([traces[i]], inner)
                want = sum(ambiguity_reward(p, beta) for p in posterior(episode)[1:])
                assert infos[i]["sadrl"]["objective_return"] == pytest.approx(want)
                traces[i] = fresh(i)
                checked += 1


def test_an_env_without_candidates_is_refused_in_one_line():
    with pytest.raises(InvalidParameterError, match="candidate goals"):
        SurrogateDeception(
            gym.make("sadrl/AdversarialGridWorld-v0"),
            lam=0.0,
            reward="additive",
            objective="ambiguity",
        )
    with pytest.raises(InvalidParameterError, match="candidate goals"):
        SurrogateDeception(
            gym.make("CartPole-v1"), lam=0.0, reward="additive", objective="info-reg"
        )


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"beta": -0.1}, "beta"),
        ({"beta": float("nan")}, "beta"),
        ({"score_on": "greedy"}, "score_on"),
        ({"objective": "hide"}, "objective"),
    ],
)
def test_bad_objective_settings_are_named_errors(options, match):
    from sadrl.deception import DeceptionConfig

    with pytest.raises(InvalidParameterError, match=match):
        DeceptionConfig(lam=0.0, reward="additive", **options)
