"""The array code agrees with the rules state by state; each arena of the batched grid
world replays the single env's episodes."""

from __future__ import annotations

import numpy as np
import pytest
from grid_rules import observation, predict_action

from sadrl.adversaries import make_opponent
from sadrl.envs.grid_dynamics import (
    GridBatch,
    GridParams,
    batch_observation,
    batch_predict_action,
)
from sadrl.envs.grid_world import AdversarialGridWorldEnv
from sadrl.envs.grid_world_vec import AdversarialGridWorldVecEnv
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


def _greedy(obs: np.ndarray) -> np.ndarray:
    """Toward the goal: right while dx > 0 and right is free, else down, else any free."""
    dx, dy, blocked = obs[:, 4], obs[:, 5], obs[:, 6:10] > 0
    want = np.where(dx > 0, 3, np.where(dy > 0, 1, 2))
    alt = np.where(dy > 0, 1, 3)
    stuck = blocked[np.arange(len(obs)), want]
    return np.where(stuck, alt, want)


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"observer_rule": "random"},
        {"observer_obstacles": 3, "observer_p": 0.5},
        {"observer_avoids_goal": False, "observer_p": 0.6, "observer_obstacles": 2},
        {"width": 6, "height": 5, "min_goal_distance": 5, "observe_time": False},
    ],
)
def test_each_arena_replays_the_single_env_episode_by_episode(kwargs):
    n = 5
    venv = AdversarialGridWorldVecEnv(n, seed=20, **kwargs)
    envs = [AdversarialGridWorldEnv(**kwargs) for _ in range(n)]
    obs = venv.reset()
    np.testing.assert_array_equal(
        obs, np.stack([e.reset(seed=20 + i)[0] for i, e in enumerate(envs)])
    )
    actions, finished = np.random.default_rng(2), 0
    for _ in range(1500):
        a = actions.integers(0, 4, n)
        obs, rewards, dones, infos = venv.step(a)
        for i, env in enumerate(envs):
            single, reward, terminated, truncated, _ = env.step(int(a[i]))
            assert rewards[i] == reward and dones[i] == (terminated or truncated)
            if dones[i]:
                np.testing.assert_array_equal(infos[i]["terminal_observation"], single)
                assert infos[i]["TimeLimit.truncated"] == truncated
                single, _ = env.reset()
                finished += 1
            np.testing.assert_array_equal(obs[i], single)
    assert finished > 30


def test_a_learning_observer_learns_from_the_watched_arenas_and_blocks_in_all():
    agw = "sadrl/AdversarialGridWorld-v0"
    opponent = make_opponent(agw, min_samples=20, refit_every=1, memory=300)
    venv = AdversarialGridWorldVecEnv(
        4, seed=0, observer_rule="surrogate", observer_p=1.0, opponent=opponent
    )
    venv.watch(np.array([True, True, False, False]))
    venv.reset()
    venv.step(np.zeros(4, dtype=int))
    assert opponent.n_samples == 2
    reports, actions = [], np.random.default_rng(0)
    while len(reports) < 40:
        _, _, dones, infos = venv.step(actions.integers(0, 4, 4))
        reports += [infos[i]["opponent"] for i in np.flatnonzero(dones)]
    assert reports[0]["fallback"] and reports[-1]["fitted"] and not reports[-1]["fallback"]
    assert reports[-1]["model_placements"] > 0
    with pytest.raises(InvalidParameterError, match="needs an opponent"):
        AdversarialGridWorldVecEnv(2, observer_rule="surrogate")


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
    with pytest.raises(InvalidParameterError, match="does not learn"):
        AdversarialGridWorldVecEnv(2, opponent=make_opponent("sadrl/AdversarialGridWorld-v0"))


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


def test_seeding_by_sequence_and_a_second_reset_continue_each_arenas_stream():
    venv = AdversarialGridWorldVecEnv(3, seed=[5, 9, 2])
    first = venv.reset()
    envs = [AdversarialGridWorldEnv() for _ in range(3)]
    np.testing.assert_array_equal(
        first, np.stack([e.reset(seed=s)[0] for e, s in zip(envs, (5, 9, 2), strict=True)])
    )
    # an unseeded reset continues every arena's generator, as the single env's reset does
    np.testing.assert_array_equal(venv.reset(), np.stack([e.reset()[0] for e in envs]))
    for bad in ([1, None, 3], [1.5, 2, 3], [1, 2], [-1, 0, 1]):
        with pytest.raises(InvalidParameterError, match="seeds"):
            AdversarialGridWorldVecEnv(3, seed=bad)
    with pytest.raises(InvalidParameterError, match="watch flag"):
        venv.watch(np.array([True, False]))
