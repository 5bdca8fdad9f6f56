"""The policy's mode for ``score_on="mode"``: a batched function handed to the wrappers.

DQN's mode is its argmax Q, PPO's and A2C's their distribution's mode (SB3's
``policy.predict(..., deterministic=True)``: one forward pass over an episode's states at
its end). The network is the model's current one when the episode ends.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from sadrl.errors import InvalidParameterError
from sadrl.wrappers.env import ModePolicy, SurrogateDeception
from sadrl.wrappers.sb3 import SurrogateDeceptionVecEnv

__all__ = ["attach_mode_policy", "mode_policy"]


def mode_policy(model: BaseAlgorithm) -> ModePolicy:
    """``model``'s mode action at each of a batch of observations."""
    policy = model.policy

    def mode(observations: np.ndarray) -> np.ndarray:
        actions, _ = policy.predict(np.asarray(observations), deterministic=True)
        return np.asarray(actions)

    return mode


def attach_mode_policy(env: VecEnv | gym.Env, model: BaseAlgorithm) -> None:
    """Hand ``model``'s mode to every deception wrapper of ``env`` (a training or
    evaluation VecEnv, its wrappers walked, or a single wrapped env)."""
    mode = mode_policy(model)
    inner: Any = env
    while True:
        if isinstance(inner, (SurrogateDeceptionVecEnv, SurrogateDeception)):
            inner.set_mode_policy(mode)
            return
        if isinstance(inner, DummyVecEnv):
            for sub in inner.envs:
                attach_mode_policy(sub, model)
            return
        nxt = getattr(inner, "venv", None) or getattr(inner, "env", None)
        if nxt is None:
            raise InvalidParameterError("score_on='mode': no sadrl deception wrapper in this env")
        inner = nxt
