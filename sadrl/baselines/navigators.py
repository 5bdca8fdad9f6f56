"""Scripted reference policies with SB3's ``predict`` signature (single or batched obs)."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

__all__ = [
    "NAVIGATORS",
    "ConstantPolicy",
    "GoalwardNavigator",
    "GreedyNavigator",
    "RandomPolicy",
    "StallNavigator",
]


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


# Grid-world observation indices (see the AdversarialGridWorldEnv docstring): the goal offsets
# dx, dy and the blocked flags of up, down, left, right (+1 blocked).
_DX, _DY, _BLOCKED = 4, 5, slice(6, 10)
_UP, _DOWN, _LEFT, _RIGHT = range(4)


def _goalward(obs: np.ndarray) -> list[int]:
    """Moves that reduce the Manhattan distance to the goal, larger offset first."""
    dx, dy = float(obs[_DX]), float(obs[_DY])
    moves = []
    if dx:
        moves.append((abs(dx), _RIGHT if dx > 0 else _LEFT))
    if dy:
        moves.append((abs(dy), _DOWN if dy > 0 else _UP))
    return [a for _, a in sorted(moves, key=lambda m: -m[0])]


class _Navigator:
    """A scripted grid-world navigator: one action per observation (or per row)."""

    def __init__(self, observation_space: spaces.Space, seed: int = 0) -> None:
        self.observation_space = observation_space
        self.rng = np.random.default_rng(seed)

    def act(self, obs: np.ndarray) -> int:
        raise NotImplementedError

    def predict(self, obs: Any, deterministic: bool = True) -> tuple[Any, None]:
        """The navigator's action for one observation, or one per row of a batch."""
        obs = np.asarray(obs)
        if _batch_size(obs, self.observation_space) is None:
            return np.int64(self.act(obs)), None
        return np.array([self.act(o) for o in obs], dtype=np.int64), None


class GreedyNavigator(_Navigator):
    """Deterministic greedy path: the free goal-ward move along the larger offset first,
    else the other goal-ward move, else the first free move (up, down, left, right)."""

    def act(self, obs: np.ndarray) -> int:
        free = obs[_BLOCKED] < 0
        for a in _goalward(obs):
            if free[a]:
                return a
        return int(np.argmax(free)) if free.any() else _UP


class GoalwardNavigator(_Navigator):
    """Randomised goal-ward path: a uniformly random free goal-ward move, else a
    uniformly random free move (seeded)."""

    def act(self, obs: np.ndarray) -> int:
        free = obs[_BLOCKED] < 0
        options = [a for a in _goalward(obs) if free[a]] or list(np.flatnonzero(free))
        return int(self.rng.choice(options)) if options else _UP


class StallNavigator(_Navigator):
    """Stalls: always pushes up, into the top wall of the start cell, so it never moves;
    its episode ends at the time limit unless the observer walls it in."""

    def act(self, obs: np.ndarray) -> int:
        return _UP


class _UniformNavigator(_Navigator):
    """Uniformly random moves (seeded)."""

    def act(self, obs: np.ndarray) -> int:
        return int(self.rng.integers(4))


#: name -> (navigator class, description): the grid world's scripted references
NAVIGATORS: dict[str, tuple[type[_Navigator], str]] = {
    "uniform random": (_UniformNavigator, "a uniformly random move each step"),
    "greedy path": (GreedyNavigator, "deterministic: the free goal-ward move, larger offset first"),
    "goal-ward random": (GoalwardNavigator, "a uniformly random free goal-ward move"),
    "stall": (StallNavigator, "always up, into the start cell's wall"),
}
