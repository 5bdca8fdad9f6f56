"""The env factory: one place that fixes the wrapper order for every run.

``gymnasium.make(id)`` → ``Monitor`` (so its return is the true task return) →
``SurrogateDeception`` → SB3 ``DummyVecEnv``.
"""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from sadrl.errors import UnknownNameError
from sadrl.training.config import TrainConfig
from sadrl.wrappers import SurrogateDeception

__all__ = ["check_env_id", "make_env", "make_vec_env"]


def check_env_id(env_id: str) -> None:
    """Raise :class:`UnknownNameError` unless ``env_id`` is a registered Gymnasium id."""
    import sadrl.envs  # noqa: F401 - registers sadrl's ids

    try:
        gym.spec(env_id)
    except gym.error.Error as err:
        raise UnknownNameError(f"unknown environment {env_id!r} ({err})") from None


def make_env(config: TrainConfig, rank: int = 0) -> Callable[[], gym.Env]:
    """A thunk building sub-env ``rank`` of ``config`` (SB3 ``make_env`` style)."""

    def thunk() -> gym.Env:
        env = gym.make(config.env, **config.env_kwargs)
        env = Monitor(env)
        return SurrogateDeception(
            env,
            lam=config.lam,
            surrogate=config.surrogate,
            reward=config.reward,  # type: ignore[arg-type]
            epsilon=config.epsilon,
            val_fraction=config.val_fraction,
            horizon=config.horizon,
            seed=config.seed + rank,
        )

    return thunk


def make_vec_env(config: TrainConfig) -> VecEnv:
    """``config.n_envs`` wrapped envs in a DummyVecEnv (faster here than subprocesses)."""
    check_env_id(config.env)
    return DummyVecEnv([make_env(config, rank) for rank in range(config.n_envs)])
