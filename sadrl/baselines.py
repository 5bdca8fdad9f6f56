"""Scripted reference policies with SB3's ``predict`` signature (single or batched obs)."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

__all__ = ["ConstantPolicy", "RandomPolicy"]


def _batch_size(obs: Any, observation_space: spaces.Space) -> int | None:
    shape = np.shape(obs)
    return shape[0] if len(shape) > len(observation_space.shape) else None


class RandomPolicy:
    """Uniform random actions from a seeded action space, whatever the observation."""

    def __init__(self, observation_space: spaces.Space, action_space: spaces.Space, seed: int = 0):
        self.observation_space = observation_space
        self.action_space = action_space
        self.action_space.seed(seed)

    def predict(self, obs: Any, deterministic: bool = True) -> tuple[Any, None]:
        """One random action, or one per row of a batch of observations."""
        n = _batch_size(obs, self.observation_space)
        if n is None:
            return self.action_space.sample(), None
        return np.stack([self.action_space.sample() for _ in range(n)]), None


class ConstantPolicy:
    """Always the same action (e.g. a straight-line minnow: full speed, no turn)."""

    def __init__(self, observation_space: spaces.Space, action: Any):
        self.observation_space = observation_space
        self.action = np.asarray(action)

    def predict(self, obs: Any, deterministic: bool = True) -> tuple[Any, None]:
        """The constant action, repeated for a batch of observations."""
        n = _batch_size(obs, self.observation_space)
        return (self.action if n is None else np.repeat(self.action[None], n, axis=0)), None
