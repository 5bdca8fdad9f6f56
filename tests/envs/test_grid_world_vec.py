"""The batched grid world agrees with the single env's rules, state by state."""

from __future__ import annotations

import numpy as np
import pytest

from sadrl.envs.grid_world import (
    AdversarialGridWorldEnv,
    GridParams,
    observation,
    predict_action,
)
from sadrl.envs.grid_world_vec import (
    AdversarialGridWorldVecEnv,
    GridBatch,
    batch_observation,
    batch_predict_action,
)
from sadrl.errors import InvalidActionError, InvalidParameterError

P = GridParams()


def _random_batch(n: int, rng: np.random.Generator) -> GridBatch:
    b = GridBatch(n, P)
    b.nav = rng.integers(0, 10, (n, 2))
    b.goal = rng.integers(0, 10, (n, 2))
    b.obstacles = rng.random((n, 10, 10)) < 0.2
    b.steps = rng.integers(0, 100, n)
    return b


def test_batched_features_equal_the_single_env_features():
    rng = np.random.default_rng(0)
    b = _random_batch(200, rng)
    obs = batch_observation(b, P)
    for i in range(200):
        cells = {(int(x), int(y)) for y, x in zip(*np.nonzero(b.obstacles[i]), strict=True)}
        single = observation(tuple(b.nav[i]), tuple(b.goal[i]), cells, int(b.steps[i]), P)
        np.testing.assert_array_equal(obs[i], single)


def test_batched_prediction_equals_predict_action():
    rng = np.random.default_rng(1)
    history = rng.integers(0, 4, (500, 100)).astype(np.int8)
    lengths = rng.integers(1, 20, 500)
    got = batch_predict_action(history, lengths, 8)
    for i in range(500):
        assert got[i] == predict_action(history[i, : lengths[i]].tolist(), 8)


def _goal_rate(policy, episodes: int, vec: bool) -> float:
    """Goal rate of a scripted policy over many episodes."""
    wins: list[bool] = []
    if vec:
        venv = AdversarialGridWorldVecEnv(64, seed=0)
        obs = venv.reset()
        while len(wins) < episodes:
            obs, _, dones, infos = venv.step(policy(obs))
            wins += [infos[i]["task_outcome"] > 0 for i in np.flatnonzero(dones)]
        return float(np.mean(wins[:episodes]))
    env = AdversarialGridWorldEnv()
    for k in range(episodes):
        obs, _ = env.reset(seed=k)
        while True:
            obs, _, term, trunc, info = env.step(int(policy(obs[None])[0]))
            if term or trunc:
                wins.append(info["task_outcome"] > 0)
                break
    return float(np.mean(wins))


def _greedy(obs: np.ndarray) -> np.ndarray:
    """Toward the goal: right while dx > 0 and right is free, else down, else any free."""
    dx, dy, blocked = obs[:, 4], obs[:, 5], obs[:, 6:10] > 0
    want = np.where(dx > 0, 3, np.where(dy > 0, 1, 2))
    alt = np.where(dy > 0, 1, 3)
    stuck = blocked[np.arange(len(obs)), want]
    return np.where(stuck, alt, want)


def test_outcomes_agree_in_distribution_with_the_single_env():
    single = _goal_rate(_greedy, 2000, vec=False)
    batched = _goal_rate(_greedy, 2000, vec=True)
    assert 0.1 < single < 0.9  # a rate that can differ
    # two binomial rates of 2000 episodes: 4 standard errors of their difference
    se = np.sqrt(2 * single * (1 - single) / 2000)
    assert abs(single - batched) < 4 * se + 1e-9, (single, batched)


def test_vec_env_is_seeded_and_checks_its_input():
    def run(seed):
        venv = AdversarialGridWorldVecEnv(8, seed=seed)
        obs = venv.reset()
        out = []
        for _t in range(300):
            obs, r, _d, _ = venv.step(_greedy(obs))
            out.append(r.copy())
        return np.array(out)

    np.testing.assert_array_equal(run(3), run(3))
    assert not np.array_equal(run(3), run(4))
    venv = AdversarialGridWorldVecEnv(2, seed=0)
    venv.reset()
    with pytest.raises(InvalidActionError):
        venv.step(np.array([0, 7]))
    with pytest.raises(InvalidParameterError, match="single env only"):
        AdversarialGridWorldVecEnv(2, observer_rule="surrogate")


def test_vec_env_obstacles_never_cover_navigator_or_goal():
    venv = AdversarialGridWorldVecEnv(32, seed=5, observer_p=1.0)
    venv.reset()
    rng = np.random.default_rng(0)
    for _ in range(500):
        _obs, _, dones, infos = venv.step(rng.integers(0, 4, 32))
        b = venv._batch
        rows = np.arange(32)
        assert not b.obstacles[rows, b.nav[:, 1], b.nav[:, 0]].any()
        assert not b.obstacles[rows, b.goal[:, 1], b.goal[:, 0]].any()
        for i in np.flatnonzero(dones):
            assert infos[i]["task_outcome"] in (-1.0, 1.0)


def test_batched_env_hides_the_step_counter_like_the_single_env():
    hidden = GridParams(observe_time=False)
    rng = np.random.default_rng(1)
    b = _random_batch(50, rng)
    obs = batch_observation(b, hidden)
    for i in range(50):
        cells = {(int(x), int(y)) for y, x in zip(*np.nonzero(b.obstacles[i]), strict=True)}
        single = observation(tuple(b.nav[i]), tuple(b.goal[i]), cells, int(b.steps[i]), hidden)
        np.testing.assert_allclose(obs[i], single, atol=1e-6)
    assert (obs[:, 12] == -1.0).all()
    venv = AdversarialGridWorldVecEnv(4, seed=0, observe_time=False)
    assert (venv.reset()[:, 12] == -1.0).all()
