"""Seeded episodes of both domains, single env and VecEnv, hashed: any change to how the
envs compute must play them bit for bit (observations, rewards, end flags, infos and the
single env's generator state after each episode).

The constants were made with the numpy code before the compiled kernels; regenerate them
only for a deliberate change of the rules (``python tests/envs/test_episode_hashes.py``).
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import sadrl  # noqa: F401  (registers the envs)
from sadrl.envs.grid_world_vec import AdversarialGridWorldVecEnv
from sadrl.envs.sharks_minnows_vec import SharksAndMinnowsVecEnv

AGW, SAM = "sadrl/AdversarialGridWorld-v0", "sadrl/SharksAndMinnows-v0"
GRID_OPTIONS: list[dict[str, Any]] = [
    {},
    {"decoys": 2},
    {"observer_rule": "random"},
    {"observer_p": 0.5, "observer_obstacles": 2, "observer_avoids_goal": False, "max_steps": 40},
]
SAM_OPTIONS: list[dict[str, Any]] = [
    {},
    {"shark_speed_fraction": 0.5, "capture_radius": 3.0, "max_steps": 150},
]
#: (single env, VecEnv) hashes per option set, made with the code before the kernels.
GRID_HASHES: list[tuple[str, str]] = [
    (
        "bdfae8df79ffb381596e00c6009317ff5d7193b8020952c4a07a656b176ee583",
        "d015ce6fb8e3c95001f46b0c243ebefd0ecbc45f0be2a1815899938c310e0298",
    ),
    (
        "2da99df4e4ccd4b343ace5564b55a3f0e35566e8806ca3ed56a70cf01edf8121",
        "395014273483045ff1985b1cf1945a9133daef8a8c41640c0fb9d0ff140817f1",
    ),
    (
        "10381ca72a891c27125da740eecbf0d1059fe70f2054bd15b9474e7c365bcc0a",
        "2ba35b70018108e9499cee2bffbf88825842096f29b9a2382831ef2dd9d8cc13",
    ),
    (
        "929c099877a0a9810caad69e11ce90a190640e19874f73178429b921127fa656",
        "dc08e18b7c694bd0ad2abb1ad5da1c8218ecba9c96e68a198ebabc6a236e3431",
    ),
]
SAM_HASHES: list[tuple[str, str]] = [
    (
        "5d303f10e89cbfcdf6fa3d807937408a7e4f2ebdf0dcff527022869bbdb17846",
        "4e192b82ce101b9dae182b39fdf92021ba3a63fb1c476f4b5996dd80eadf458d",
    ),
    (
        "a6ecbe4813dca061f346344eecd61c9a277752397c410445cad8d808979e3fac",
        "38ffd901e060257258a1b60e35c62bd26d37c4638cb5c00143d97892326a01f3",
    ),
]


def _update(h: Any, *arrays: Any) -> None:
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str(a.dtype).encode())
        h.update(a.tobytes())


def _info(h: Any, info: Any) -> None:
    h.update(json.dumps(info, sort_keys=True, default=str).encode())


def _random_action(rng: np.random.Generator, grid: bool, n: int | None = None) -> Any:
    if grid:
        return int(rng.integers(4)) if n is None else rng.integers(0, 4, n)
    shape = (2,) if n is None else (n, 2)
    return rng.uniform(-1, 1, shape).astype(np.float32)


def single_hash(env_id: str, options: dict[str, Any], seeds: int = 8, steps: int = 300) -> str:
    """Episodes of the single env through ``gym.make`` for seeds 0.. (each at most
    ``steps`` steps), and its generator's state after each."""
    env = gym.make(env_id, **options)
    grid = env_id == AGW
    h = hashlib.sha256()
    for seed in range(seeds):
        rng = np.random.default_rng(seed)
        obs, info = env.reset(seed=seed)
        _update(h, obs)
        _info(h, info)
        for _ in range(steps):
            obs, r, te, tr, info = env.step(_random_action(rng, grid))
            _update(h, obs, np.array([r, te, tr], dtype=np.float64))
            _info(h, info)
            if te or tr:
                break
        _info(h, env.unwrapped.np_random.bit_generator.state)
    return h.hexdigest()


def vec_hash(env_id: str, options: dict[str, Any], n: int = 8, steps: int = 300) -> str:
    """``steps`` steps of the VecEnv of ``n`` arenas (auto-reset), seed 5."""
    grid = env_id == AGW
    cls: Any = AdversarialGridWorldVecEnv if grid else SharksAndMinnowsVecEnv
    venv = cls(n, seed=5, **options)
    rng = np.random.default_rng(0)
    h = hashlib.sha256()
    _update(h, venv.reset())
    for _ in range(steps):
        obs, r, d, infos = venv.step(_random_action(rng, grid, n))
        _update(h, obs, r, d)
        _info(h, infos)
    return h.hexdigest()


@pytest.mark.parametrize(("options", "hashes"), list(zip(GRID_OPTIONS, GRID_HASHES, strict=True)))
def test_grid_world_episodes_are_pinned(options, hashes):
    assert (single_hash(AGW, options), vec_hash(AGW, options)) == hashes


@pytest.mark.parametrize(("options", "hashes"), list(zip(SAM_OPTIONS, SAM_HASHES, strict=True)))
def test_sharks_and_minnows_episodes_are_pinned(options, hashes):
    assert (single_hash(SAM, options), vec_hash(SAM, options)) == hashes


if __name__ == "__main__":  # print the constants
    for env_id, sets in ((AGW, GRID_OPTIONS), (SAM, SAM_OPTIONS)):
        print(env_id)
        for opts in sets:
            print(f'    ("{single_hash(env_id, opts)}", "{vec_hash(env_id, opts)}"),')
