"""EpisodeMemory: the pairs a surrogate with memory has watched across episodes.

SAD-RL's paper surrogate sees one episode; an opponent watches many. With
``memory=K`` the surrogate is fitted on the (observation, action) pairs of the previous
K episodes as well as this episode's training split. The fit's cost is bounded by
``max_pairs``: beyond it a uniform random subset of the remembered pairs, drawn from
the memory's own seeded generator (so the split and surrogate stream of the scorer is
the same as without memory).
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

__all__ = ["EpisodeMemory"]


class EpisodeMemory:
    """The (features, targets) of the last ``episodes`` episodes, oldest dropped first."""

    def __init__(self, episodes: int, max_pairs: int, seed: Any = None) -> None:
        self.episodes = int(episodes)
        self.max_pairs = int(max_pairs)
        self._held: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=max(self.episodes, 1))
        self.rng = np.random.default_rng(seed)

    def __len__(self) -> int:
        """How many episodes it holds."""
        return len(self._held) if self.episodes else 0

    def reseed(self, seed: Any) -> None:
        """Restart the subset stream from ``seed``."""
        self.rng = np.random.default_rng(seed)

    def clear(self) -> None:
        """Forget every episode."""
        self._held.clear()

    def add(self, features: np.ndarray, targets: np.ndarray) -> None:
        """Remember one finished episode's pairs (copied); nothing with ``episodes=0``."""
        if self.episodes:
            self._held.append((np.array(features, copy=True), np.array(targets, copy=True)))

    def pairs(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The remembered pairs (at most ``max_pairs``, a seeded uniform subset beyond
        it, in their original order), or None when it holds nothing."""
        if not len(self):
            return None
        x = np.concatenate([h[0] for h in self._held])
        y = np.concatenate([h[1] for h in self._held])
        if len(y) > self.max_pairs:
            keep = np.sort(self.rng.choice(len(y), size=self.max_pairs, replace=False))
            x, y = x[keep], y[keep]
        return x, y

    def state(self) -> dict[str, Any]:
        """What a resumed run needs: the held episodes and the generator's state."""
        return {"held": list(self._held), "rng": self.rng.bit_generator.state}

    def restore(self, state: dict[str, Any]) -> None:
        """Put back a :meth:`state`."""
        self._held.clear()
        self._held.extend(state["held"])
        self.rng.bit_generator.state = state["rng"]
