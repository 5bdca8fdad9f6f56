"""The Gymnasium vector forms of the batched envs (their ``vector_entry_point``)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import sadrl  # noqa: F401  (registers the envs)
from sadrl.envs.gym_vector import NativeVectorEnv
from sadrl.errors import InvalidParameterError
from sadrl.wrappers.vector import SurrogateDeceptionVectorEnv

AGW, SAM = "sadrl/AdversarialGridWorld-v0", "sadrl/SharksAndMinnows-v0"


def _actions(env_id: str, n: int, rng: np.random.Generator) -> np.ndarray:
    if env_id == AGW:
        return rng.integers(0, 4, n)
    return np.stack([np.ones(n), rng.uniform(-0.5, 0.5, n)], axis=1).astype(np.float32)


def _same_step(vec, env_id: str, steps: int) -> list:
    rng, out = np.random.default_rng(0), []
    obs, _ = vec.reset(seed=7)
    out.append(obs)
    for _ in range(steps):
        obs, reward, terminated, truncated, info = vec.step(_actions(env_id, vec.num_envs, rng))
        out += [obs, reward, terminated, truncated]
        if "_final_obs" in info:
            done = np.flatnonzero(info["_final_obs"])
            out += [np.stack(info["final_obs"][done])]
            out += [info["final_info"]["task_outcome"][done]]
    return out


@pytest.mark.parametrize(("env_id", "steps"), [(AGW, 400), (SAM, 250)])
def test_the_vector_form_plays_what_sync_vector_env_of_single_envs_plays(env_id, steps):
    native = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(native, NativeVectorEnv)
    assert native.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    sync = SyncVectorEnv(
        [lambda: gym.make(env_id) for _ in range(3)], autoreset_mode=AutoresetMode.SAME_STEP
    )
    got, want = _same_step(native, env_id, steps), _same_step(sync, env_id, steps)
    assert len(got) == len(want) and len(got) > 4 * steps + 1  # some episodes ended
    for a, b in zip(got, want, strict=True):
        # rewards: the batched envs return float32 (as SB3 VecEnvs do)
        np.testing.assert_array_equal(np.float32(a), np.float32(b))


def test_the_vector_form_takes_the_sadrl_vector_wrapper():
    vec = SurrogateDeceptionVectorEnv(
        gym.make_vec(AGW, num_envs=4, vectorization_mode="vector_entry_point"), 0.5, seed=0
    )
    vec.reset(seed=0)
    rng, scored = np.random.default_rng(1), 0
    for _ in range(300):
        *_, info = vec.step(rng.integers(0, 4, 4))
        scored += int(info.get("_sadrl", np.zeros(4, dtype=bool)).sum())
    assert scored > 5


def test_vector_reset_checks_its_arguments():
    vec = gym.make_vec(AGW, num_envs=2, vectorization_mode="vector_entry_point")
    with pytest.raises(InvalidParameterError, match="seeds"):
        vec.reset(seed=[1, 2, 3])
    with pytest.raises(InvalidParameterError, match="options"):
        vec.reset(options={"x": 1})
    obs, _ = vec.reset(seed=[4, 9])
    np.testing.assert_array_equal(obs[1], gym.make(AGW).reset(seed=9)[0])


def test_make_vec_picks_the_batched_form_unless_told_otherwise():
    assert isinstance(gym.make_vec(AGW, num_envs=2), NativeVectorEnv)
    sync = gym.make_vec(AGW, num_envs=2, vectorization_mode="sync")
    assert isinstance(sync, SyncVectorEnv)
    assert sync.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
