"""Decoy goals in the grid world: decoys=0 is today's env bit for bit, the real goal's
place among the sorted candidates tells nothing, the views hide goal and decoys."""

from __future__ import annotations

import hashlib
import json

import gymnasium as gym
import numpy as np
import pytest
from scipy import stats

import sadrl
from sadrl.envs.grid_world import GOAL_FEATURES, GridParams
from sadrl.envs.grid_world_vec import AdversarialGridWorldVecEnv
from sadrl.errors import InvalidParameterError
from sadrl.judging.declarations import resolve_view

DECOY = "sadrl/DecoyGridWorld-v0"
OPTION_SETS = [
    {},
    {"observer_p": 0.5, "observer_obstacles": 2},
    {"observer_rule": "random"},
    {"observe_time": False, "width": 8, "height": 12, "min_goal_distance": 8},
    {"observer_avoids_goal": False, "max_steps": 30},
]
#: (single env, VecEnv) hashes of each option set's episodes, made with the code before
#: decoys existed (same script as below): decoys=0 must play them bit for bit.
BEFORE = [
    (
        "b7ea7b25656bcb38efbc300da7da48ce8f92e2cf6be4c5b2a571da8c765621db",
        "8cd1422fdd631319ab431f1f64fe758e38f6fc2e0ef39075908e15010b1df6a3",
    ),
    (
        "1e18cf2004202e5bb1c8059a2003451428928eaf3b74375e5e002955e42c3381",
        "4c9b64785ba07791007b5fc268df686637ddf350e10e65c575979fcd0b215b5b",
    ),
    (
        "0399f0ce8a53a8755e37af2ab93fa1f69d891a702f98a7af0ed26203085d9a74",
        "8f6161193893876b8cbd5504175228db60b81d3ec5b63bd58f7ad9dfe1e8d1be",
    ),
    (
        "758b724304763df7413282a1a0c3b77d5f4c8a467c435c31a10126984a1d3f9a",
        "b7cce0cf061b353ddcf412868f3091df5007ef3564aba448cc99ebf82d0d453a",
    ),
    (
        "e7b8dca2b706e539b56fcca4a2eeb172ca53955dcc64493b5b81f29dada9afa9",
        "81a2ce725ae41736a0b5c8eaa60687a711cd42ec7acc9a8145518c2aea3dd313",
    ),
]


def _update(h, *arrays):
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str(a.dtype).encode())
        h.update(a.tobytes())


def _single_hash(options: dict) -> str:
    env = gym.make("sadrl/AdversarialGridWorld-v0", **options)
    h = hashlib.sha256()
    for seed in range(12):
        rng = np.random.default_rng(seed)
        obs, info = env.reset(seed=seed)
        _update(h, obs)
        h.update(json.dumps(info, sort_keys=True).encode())
        while True:
            obs, r, te, tr, info = env.step(int(rng.integers(4)))
            _update(h, obs, np.array([r, te, tr], dtype=np.float64))
            h.update(json.dumps(info, sort_keys=True, default=str).encode())
            if te or tr:
                break
    return h.hexdigest()


def _vec_hash(options: dict) -> str:
    venv = AdversarialGridWorldVecEnv(8, seed=5, **options)
    rng = np.random.default_rng(0)
    h = hashlib.sha256()
    _update(h, venv.reset())
    for _ in range(80):
        obs, r, d, infos = venv.step(rng.integers(0, 4, 8))
        _update(h, obs, r, d)
        h.update(json.dumps(infos, sort_keys=True, default=str).encode())
    return h.hexdigest()


@pytest.mark.parametrize(("options", "before"), list(zip(OPTION_SETS, BEFORE, strict=True)))
def test_no_decoys_plays_todays_episodes_bit_for_bit(options, before):
    assert (_single_hash(options), _vec_hash(options)) == before
    assert (_single_hash(options | {"decoys": 0}), _vec_hash(options | {"decoys": 0})) == before


def test_the_real_goals_place_among_the_sorted_candidates_is_uniform():
    env = gym.make(DECOY)
    counts = np.zeros(3)
    for seed in range(2000):
        _, info = env.reset(seed=seed)
        cands = info["candidates"]
        assert list(cands) == sorted(cands) and len(set(cands)) == 3
        counts[cands.index(env.unwrapped.goal)] += 1
    assert stats.chisquare(counts).pvalue > 0.001


def test_candidates_are_separated_goal_cells_and_decoys_are_observed():
    env = gym.make(DECOY, decoy_separation=7)
    goals = set(sadrl.envs.grid_world.goal_candidates(GridParams()))
    for seed in range(200):
        obs, info = env.reset(seed=seed)
        cands = np.array(info["candidates"])
        assert {tuple(c) for c in cands.tolist()} <= goals
        dist = np.abs(cands[:, None] - cands[None]).sum(axis=2)
        assert dist[~np.eye(3, dtype=bool)].min() >= 7
        assert env.unwrapped.candidates == info["candidates"]
        assert sorted([env.unwrapped.goal, *env.unwrapped.decoys]) == list(info["candidates"])
        # the decoys' cells are appended, scaled as the goal's (x, y at indices 2, 3)
        for j, (x, y) in enumerate(env.unwrapped.decoys):
            assert obs[13 + 2 * j] == pytest.approx(2 * x / 9 - 1)
            assert obs[14 + 2 * j] == pytest.approx(2 * y / 9 - 1)
    assert env.observation_space.shape == (17,)


def test_the_vecenv_replays_the_single_decoy_env():
    venv = AdversarialGridWorldVecEnv(4, seed=10, decoys=3)
    first = venv.reset()
    for i in range(4):
        env = gym.make("sadrl/AdversarialGridWorld-v0", decoys=3)
        obs, info = env.reset(seed=10 + i)
        np.testing.assert_array_equal(first[i], obs)
        assert venv.reset_infos[i]["candidates"] == info["candidates"]


def test_the_goal_blind_view_lacks_every_goal_and_decoy_column():
    env = gym.make(DECOY)
    n = env.observation_space.shape[0]
    for view in ("goal-blind", "candidates"):
        _, cols = resolve_view(env, view, n)
        assert not set(cols) & set(GOAL_FEATURES)
        assert max(cols) < 13  # no decoy column (13..16)
    assert resolve_view(env, None, n)[0] == "goal-blind"


def test_impossible_separation_is_an_error():
    with pytest.raises(InvalidParameterError):
        GridParams(decoys=3, decoy_separation=17)
    with pytest.raises(InvalidParameterError):
        GridParams(decoys=-1)


def test_batched_decoy_draws_replay_the_single_env_when_some_arenas_redraw():
    """K = 3 at separation 6 often fails a draw part-way: the arenas that did not fail
    must go on drawing their remaining decoys (a batch once left them unset)."""
    n = 64
    batched = AdversarialGridWorldVecEnv(n, seed=list(range(100, 100 + n)), decoys=3)
    obs = batched.reset()
    for i in range(n):
        single = gym.make("sadrl/AdversarialGridWorld-v0", decoys=3)
        first, info = single.reset(seed=100 + i)
        assert np.array_equal(first, obs[i])
        assert tuple(batched.reset_infos[i]["candidates"]) == tuple(info["candidates"])
