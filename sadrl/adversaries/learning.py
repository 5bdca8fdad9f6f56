"""OnlineOpponent: an opponent that learns the agent across episodes, as play goes on.

It keeps the last ``memory`` (observation, action) pairs it has seen, and refits a
fresh model of one family on them at the end of an episode: first as soon as it holds
``min_samples`` pairs, then after every ``refit_every`` further episodes. Until its
first fit it is not ``ready``, and the env falls back to its static opponent.

It is the :class:`sadrl.envs.opponent.Opponent` sadrl ships: an env receives one as its
``opponent`` argument; :func:`make_opponent` builds it with each env's settings.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.tree import DecisionTreeClassifier, DecisionTreeRegressor

from sadrl.adversaries.families import family, fit_single_threaded
from sadrl.envs.grid_world import GridParams, goal_blind_columns
from sadrl.envs.grid_world import learning_rule as grid_learning_rule
from sadrl.envs.sam_dynamics import SamParams
from sadrl.envs.sharks_minnows import learning_rule as sam_learning_rule
from sadrl.errors import InvalidParameterError, UnknownNameError

__all__ = [
    "OPPONENT_VIEWS",
    "OnlineOpponent",
    "OpponentSpec",
    "learns",
    "make_opponent",
    "with_opponent",
]

AGW_ID, SAM_ID = "sadrl/AdversarialGridWorld-v0", "sadrl/SharksAndMinnows-v0"
DECOY_ID = "sadrl/DecoyGridWorld-v0"
#: The grid worlds (their observer sees the goal-blind columns by default).
GRID_IDS = (AGW_ID, DECOY_ID)
#: Models whose predict may skip its input checks on the opponent's own view.
_PLAIN_TREES = (DecisionTreeClassifier, DecisionTreeRegressor)
#: What a grid-world opponent's model sees: the goal-blind observation (the paper's
#: observer does not know the goal) or the full one, goal included (an upper bound).
OPPONENT_VIEWS: tuple[str, ...] = ("goal-blind", "full")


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


class OnlineOpponent:
    """A cross-episode model of the agent's policy, refitted on a rolling memory."""

    def __init__(self, spec: OpponentSpec, features: tuple[int, ...] | None = None) -> None:
        """``features``: the observation columns its model sees (None: all). Integer
        actions are discrete (one class per pair), real ones continuous; the memory's
        shapes are fixed by the first pairs it observes."""
        self.spec = spec
        self.features = None if features is None else tuple(int(i) for i in features)
        self.discrete = True
        self._x: np.ndarray | None = None
        self._y: np.ndarray | None = None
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

    def _view(self, obs: np.ndarray) -> np.ndarray:
        obs = np.atleast_2d(np.asarray(obs, dtype=np.float32))
        return obs if self.features is None else obs[:, self.features]

    def observe(self, obs: np.ndarray, actions: np.ndarray) -> None:
        """Remember pairs (one, or a batch as (n, d) and (n,) / (n, k)); oldest drop out."""
        obs = self._view(obs)
        actions = np.asarray(actions)
        if self._x is None:
            self.discrete = actions.dtype.kind in "iub"
            cap = self.spec.memory
            self._x = np.zeros((cap, obs.shape[1]), dtype=np.float32)
            tail = () if self.discrete else actions.reshape(len(obs), -1).shape[1:]
            self._y = np.zeros((cap, *tail), dtype=np.int64 if self.discrete else np.float32)
        actions = actions.reshape((len(obs), *self._y.shape[1:]))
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
        x = np.ascontiguousarray(self._view(obs))
        if type(self._model) in _PLAIN_TREES and np.isfinite(x).all():
            # A tree's input checks cost ten times its prediction (~25 us against
            # ~240 us per call, and it is called every step); the view is already the
            # float32, C-ordered, finite array they would make, so the answer is theirs.
            return np.asarray(self._model.predict(x, check_input=False))
        return np.asarray(self._model.predict(x))

    def status(self) -> dict[str, int | bool | str]:
        """What an env reports in ``info["opponent"]``."""
        return {
            "model": self.spec.model,
            "fitted": self.ready,
            "n_samples": self.n_samples,
            "fits": self.fits,
        }


def _grid_learns(env_kwargs: dict[str, Any]) -> bool:
    params = {k: v for k, v in env_kwargs.items() if k != "render_mode"}
    return grid_learning_rule(GridParams.from_kwargs(params))[0]


def _sam_learns(env_kwargs: dict[str, Any]) -> bool:
    overrides = {k: v for k, v in env_kwargs.items() if k not in ("render_mode", "params")}
    return sam_learning_rule(SamParams.from_kwargs(env_kwargs.get("params"), **overrides))[0]


#: Each env's learning-opponent settings: whether its arguments make it learn (the env's
#: own rule) and the default spec (a shark refits less often: more pairs per episode).
_ENVS: dict[str, tuple[Callable[[dict[str, Any]], bool], OpponentSpec]] = {
    AGW_ID: (_grid_learns, OpponentSpec(refit_every=10, min_samples=100)),
    DECOY_ID: (_grid_learns, OpponentSpec(refit_every=10, min_samples=100)),
    SAM_ID: (_sam_learns, OpponentSpec(refit_every=20, min_samples=500)),
}


def _default_spec(env_id: str) -> OpponentSpec:
    if env_id not in _ENVS:
        raise UnknownNameError(f"no learning opponent for {env_id!r}; known: {sorted(_ENVS)}")
    return _ENVS[env_id][1]


def learns(env_id: str, env_kwargs: dict[str, Any]) -> bool:
    """Whether these env arguments (``opponent`` aside) switch on the env's learning
    opponent, by the env's own rule; bad arguments are the env's named errors."""
    if env_id not in _ENVS:
        return False
    return _ENVS[env_id][0]({k: v for k, v in env_kwargs.items() if k != "opponent"})


def make_opponent(env_id: str, *, view: str | None = None, **spec: Any) -> OnlineOpponent:
    """A fresh :class:`OnlineOpponent` for ``env_id`` with that env's default settings,
    overridden by ``spec`` (:class:`OpponentSpec` fields). ``view`` (grid world only):
    ``"goal-blind"`` (the default) or ``"full"``."""
    default = _default_spec(env_id)
    unknown = sorted(set(spec) - set(OpponentSpec.__dataclass_fields__))
    if unknown:
        raise InvalidParameterError(
            f"unknown opponent setting(s) {unknown}; known: view, "
            f"{', '.join(OpponentSpec.__dataclass_fields__)}"
        )
    settings = replace(default, **spec)
    if env_id not in GRID_IDS:
        if view not in (None, "full"):
            raise InvalidParameterError(f"{env_id}'s opponent sees the full observation only")
        return OnlineOpponent(settings)
    view = "goal-blind" if view is None else view
    if view not in OPPONENT_VIEWS:
        raise InvalidParameterError(f"unknown opponent view {view!r}; choose from {OPPONENT_VIEWS}")
    blind = goal_blind_columns(GridParams())  # no goal feature, no decoy (columns 13+)
    return OnlineOpponent(settings, blind if view == "goal-blind" else None)


def with_opponent(env_id: str, env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The env arguments with ``opponent`` made into a fresh opponent where the env learns.

    In a run's config ``env_kwargs["opponent"]`` is a dict of :func:`make_opponent`
    options (JSON, like the rest of the config); an object is passed on as it is. Options
    for an env that does not learn are an :class:`InvalidParameterError`.
    """
    kwargs = dict(env_kwargs)
    options = kwargs.pop("opponent", None)
    if not learns(env_id, kwargs):
        if options is not None:
            raise InvalidParameterError(
                f"opponent settings were given, but these {env_id} arguments have no "
                "learning opponent"
            )
        return kwargs
    if options is None or isinstance(options, dict):
        kwargs["opponent"] = make_opponent(env_id, **(options or {}))
    else:
        kwargs["opponent"] = options
    return kwargs
