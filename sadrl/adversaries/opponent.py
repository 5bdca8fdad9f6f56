"""OnlineOpponent: an opponent that learns the agent across episodes, as play goes on.

It keeps the last ``memory`` (observation, action) pairs it has seen, and refits a
fresh model of one family on them at the end of an episode: first as soon as it holds
``min_samples`` pairs, then after every ``refit_every`` further episodes. Until its
first fit it is not ``ready``, and the env falls back to its static opponent.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from sklearn.exceptions import ConvergenceWarning

from sadrl.adversaries.families import family, fit_single_threaded
from sadrl.errors import InvalidParameterError

__all__ = ["OnlineOpponent", "OpponentSpec"]


@dataclass(frozen=True)
class OpponentSpec:
    """How an env's learning opponent models the agent (checked on construction)."""

    model: str = "tree-7"
    memory: int = 20_000
    refit_every: int = 10
    min_samples: int = 100

    def __post_init__(self) -> None:
        fam = family(self.model)
        if fam.window:
            raise InvalidParameterError(
                f"opponent model {self.model!r} needs past steps; an env opponent uses "
                "per-state families only"
            )
        for name in ("memory", "refit_every", "min_samples"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise InvalidParameterError(f"opponent {name} must be an int >= 1, got {value!r}")
        if self.min_samples > self.memory:
            raise InvalidParameterError("opponent min_samples must not exceed its memory")

    @classmethod
    def from_params(cls, params: object) -> OpponentSpec:
        """The spec in an env's parameters: its ``opponent_model``, ``opponent_memory``,
        ``opponent_refit_every`` and ``opponent_min_samples`` fields."""
        return cls(
            model=params.opponent_model,  # type: ignore[attr-defined]
            memory=params.opponent_memory,  # type: ignore[attr-defined]
            refit_every=params.opponent_refit_every,  # type: ignore[attr-defined]
            min_samples=params.opponent_min_samples,  # type: ignore[attr-defined]
        )


class OnlineOpponent:
    """A cross-episode model of the agent's policy, refitted on a rolling memory."""

    def __init__(self, spec: OpponentSpec, n_features: int, action_dim: int | None) -> None:
        """``action_dim`` None means discrete actions (one integer per pair)."""
        self.spec = spec
        self.discrete = action_dim is None
        self._x = np.zeros((spec.memory, n_features), dtype=np.float32)
        shape = (spec.memory,) if self.discrete else (spec.memory, action_dim)
        self._y = np.zeros(shape, dtype=np.int64 if self.discrete else np.float32)
        self._next = 0
        self.n_samples = 0
        self.episodes_seen = 0
        self.fits = 0
        self._since_fit = 0
        self._model = None

    @property
    def ready(self) -> bool:
        """Whether a model has been fitted (else the env's static opponent acts)."""
        return self._model is not None

    def forget(self) -> None:
        """Drop the memory and the model (a fresh opponent)."""
        self._next = self.n_samples = self.episodes_seen = self.fits = self._since_fit = 0
        self._model = None

    def add(self, obs: np.ndarray, actions: np.ndarray) -> None:
        """Remember pairs (one, or a batch as (n, d) and (n,) / (n, k)); oldest drop out."""
        obs = np.asarray(obs, dtype=np.float32).reshape(-1, self._x.shape[1])
        actions = np.asarray(actions).reshape((len(obs), *self._y.shape[1:]))
        n, cap = len(obs), self.spec.memory
        if n >= cap:
            obs, actions, n = obs[-cap:], actions[-cap:], cap
        idx = (self._next + np.arange(n)) % cap
        self._x[idx] = obs
        self._y[idx] = actions
        self._next = int((self._next + n) % cap)
        self.n_samples = min(self.n_samples + n, cap)

    def end_episodes(self, count: int, rng: np.random.Generator) -> bool:
        """Note ``count`` finished episodes; refit when due. True when it refitted."""
        if count <= 0:
            return False
        self.episodes_seen += count
        self._since_fit += count
        due = self._since_fit >= self.spec.refit_every if self.ready else True
        if not due or self.n_samples < self.spec.min_samples:
            return False
        model = family(self.spec.model).estimator(self.discrete, int(rng.integers(2**31)))
        n_neighbors = getattr(model, "n_neighbors", None)
        if isinstance(n_neighbors, int) and n_neighbors > self.n_samples:
            model.set_params(n_neighbors=self.n_samples)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            fit_single_threaded(model, self._x[: self.n_samples], self._y[: self.n_samples])
        self._model, self._since_fit = model, 0
        self.fits += 1
        return True

    def predict(self, obs: np.ndarray) -> np.ndarray:
        """Predicted actions for (n, d) observations; needs :attr:`ready`."""
        if self._model is None:
            raise InvalidParameterError("the opponent has no model yet; check ready first")
        return np.asarray(self._model.predict(np.asarray(obs, dtype=np.float32)))

    def status(self) -> dict[str, int | bool | str]:
        """What an env reports in ``info["opponent"]``."""
        return {
            "model": self.spec.model,
            "fitted": self.ready,
            "n_samples": self.n_samples,
            "fits": self.fits,
        }
