"""The env factory: one place that fixes the wrapper order for every run.

Gymnasium envs: ``gymnasium.make(id)`` → ``Monitor`` (so its return is the true task
return) → ``SurrogateDeception`` → ``DummyVecEnv``. Envs with a natively batched
VecEnv (``vec_env="native"``): that VecEnv → ``VecMonitor`` →
``SurrogateDeceptionVecEnv``. Either may end in ``VecNormalize`` (rewards only).

An env whose arguments switch on its learning opponent gets a fresh one here
(:func:`sadrl.adversaries.with_opponent`, configured by ``env_kwargs["opponent"]``):
each env, and each batched VecEnv, its own.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecMonitor, VecNormalize

from sadrl.adversaries.learning import with_opponent
from sadrl.deception import TASK_REWARDS
from sadrl.envs import NATIVE_VEC_ENVS
from sadrl.errors import (
    InvalidParameterError,
    MissingTaskOutcomeError,
    SadrlError,
    UnknownNameError,
)
from sadrl.training.algorithms import check_algo_space
from sadrl.training.config import TrainConfig, check_device
from sadrl.wrappers.env import SurrogateDeception
from sadrl.wrappers.sb3 import SurrogateDeceptionVecEnv

__all__ = [
    "check_config",
    "check_env_id",
    "check_task_outcome",
    "make_env",
    "make_native_vec_env",
    "make_vec_env",
]


def check_env_id(env_id: str) -> None:
    """Raise :class:`UnknownNameError` unless ``env_id`` is a registered Gymnasium id."""
    try:
        gym.spec(env_id)
    except gym.error.Error as err:
        raise UnknownNameError(f"unknown environment {env_id!r} ({err})") from None


def make_env(config: TrainConfig, rank: int = 0, **make_kwargs) -> Callable[[], gym.Env]:
    """A thunk building sub-env ``rank`` of ``config`` (SB3 ``make_env`` style)."""

    def thunk() -> gym.Env:
        env = Monitor(_make_gym_env(config, **make_kwargs))
        return SurrogateDeception(env, config.deception, seed=config.seed + rank)

    return thunk


def make_native_vec_env(config: TrainConfig, num_envs: int, seed: int) -> VecEnv:
    """The env's own batched VecEnv of ``num_envs`` arenas with the SAD-RL VecEnv wrapper."""
    if config.env not in NATIVE_VEC_ENVS:
        raise UnknownNameError(
            f"{config.env} has no native batched VecEnv; use vec_env='dummy' "
            f"(native: {', '.join(NATIVE_VEC_ENVS)})"
        )
    module, name = NATIVE_VEC_ENVS[config.env].split(":")
    cls = getattr(importlib.import_module(module), name)
    try:
        # the registered defaults first (DecoyGridWorld's decoys), as gymnasium.make does
        kwargs = {**gym.spec(config.env).kwargs, **config.env_kwargs}
        native = cls(num_envs, seed=seed, **with_opponent(config.env, kwargs))
    except TypeError as err:
        raise InvalidParameterError(f"{config.env} rejected the env arguments: {err}") from None
    venv = VecMonitor(native)
    return SurrogateDeceptionVecEnv(venv, config.deception, seed=seed)


def _make_gym_env(config: TrainConfig, **make_kwargs) -> gym.Env:
    """``gymnasium.make`` with the config's env arguments; a rejected argument is an
    :class:`InvalidParameterError`, not the env's own exception."""
    check_env_id(config.env)
    try:
        return gym.make(config.env, **with_opponent(config.env, config.env_kwargs), **make_kwargs)
    except SadrlError:
        raise
    except (TypeError, ValueError, AssertionError, gym.error.Error) as err:
        raise InvalidParameterError(
            f"{config.env} rejected the env arguments {config.env_kwargs}: {err}"
        ) from None


def check_task_outcome(config: TrainConfig, max_steps: int = 10_000) -> None:
    """Before training: a task reward (``paper``, ``task-timed``) needs an env that puts
    ``info["task_outcome"]`` on its final step.

    An env that declares it (``reports_task_outcome``) is believed; for any other, one
    seeded episode of random actions is played on a separate instance (so training's
    episodes are untouched), and a final step without ``task_outcome`` (and no
    ``timeout_outcome`` for a time-out) is a :class:`MissingTaskOutcomeError` now rather
    than at the end of the first training episode.
    """
    if config.reward not in TASK_REWARDS:
        return
    env = _make_gym_env(config)
    try:
        declared = getattr(env.unwrapped, "reports_task_outcome", None)
        if declared is True:
            return
        if declared is None:
            env.action_space.seed(config.seed)
            env.reset(seed=config.seed)
            for _ in range(max_steps):
                _, _, terminated, truncated, info = env.step(env.action_space.sample())
                if terminated or truncated:
                    timeout = getattr(env.unwrapped, "timeout_outcome", None)
                    if "task_outcome" in info or (truncated and timeout is not None):
                        return
                    break
            else:
                return  # no episode ended within max_steps: nothing to judge by
        raise MissingTaskOutcomeError(
            f"reward={config.reward!r} needs info['task_outcome'] on the final step, and "
            f"{config.env} gives none; use --reward additive (r_T - λ·A) for this env"
        )
    finally:
        env.close()


def check_config(config: TrainConfig, *, device: bool = True) -> None:
    """Refuse ``config`` as :func:`~sadrl.training.train` does before it writes anything,
    without training: the device (when ``device``: the run would start on this machine),
    a task reward's outcome, the env with its arguments, the wrapper's settings
    (surrogate, horizon, objective) and the algorithm's action space. Builds the
    training VecEnv once and closes it; ``init_model`` is not read (a curriculum's base
    may not be trained yet)."""
    if device:
        check_device(config.device)
    check_task_outcome(config)
    venv = make_vec_env(config)
    try:
        check_algo_space(config.algo, venv.action_space)
    finally:
        venv.close()


def make_vec_env(config: TrainConfig, normalize_stats: Path | None = None) -> VecEnv:
    """The training VecEnv of ``config`` (``n_envs`` sub-envs).

    With ``normalize_reward`` the rewards are scaled by a running return std; the
    statistics start from ``normalize_stats`` (a saved ``VecNormalize``) when given.
    """
    check_env_id(config.env)
    if config.vec_env == "native":
        venv = make_native_vec_env(config, config.n_envs, config.seed)
    else:
        venv = DummyVecEnv([make_env(config, rank) for rank in range(config.n_envs)])
    if not config.normalize_reward:
        return venv
    if normalize_stats is not None and Path(normalize_stats).is_file():
        return VecNormalize.load(str(normalize_stats), venv)
    gamma = float(config.algo_kwargs.get("gamma", 0.99))
    return VecNormalize(venv, norm_obs=False, norm_reward=True, gamma=gamma)
