"""Opponent-model families: the learners an adversary may fit to an agent's behaviour.

Unlike SAD-RL's per-episode surrogate, these are fitted *across* episodes: on some
episodes of an agent, then tested on others. Each family makes a fresh, seeded
scikit-learn estimator for discrete (classifier) or continuous (regressor) actions.
A family with ``window > 0`` is sequence-aware: its input is the current
observation plus the last ``window`` observations and actions (see
:func:`window_features`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator
from sklearn.ensemble import (
    HistGradientBoostingClassifier,
    HistGradientBoostingRegressor,
    RandomForestClassifier,
    RandomForestRegressor,
)
from sklearn.multioutput import MultiOutputRegressor
from sklearn.neighbors import KNeighborsClassifier, KNeighborsRegressor
from sklearn.neural_network import MLPClassifier, MLPRegressor
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.tree import DecisionTreeClassifier, DecisionTreeRegressor
from threadpoolctl import threadpool_limits

from sadrl.errors import InvalidParameterError, UnknownNameError

__all__ = [
    "FAMILIES",
    "SEQUENCE_WINDOW",
    "Family",
    "family",
    "fit_single_threaded",
    "window_features",
]

#: How many past steps the sequence-aware family sees.
SEQUENCE_WINDOW = 3


@dataclass(frozen=True)
class Family:
    """A named opponent-model family."""

    name: str
    description: str
    make: Callable[[bool, int], Any]  # (discrete, random_state) -> unfitted estimator
    window: int = 0

    def estimator(self, discrete: bool, random_state: int) -> Any:
        """A fresh estimator for discrete (classifier) or continuous (regressor) actions."""
        return self.make(discrete, int(random_state))


def _tree(depth: int | None) -> Callable[[bool, int], Any]:
    def make(discrete: bool, rs: int) -> Any:
        cls = DecisionTreeClassifier if discrete else DecisionTreeRegressor
        return cls(max_depth=depth, random_state=rs)

    return make


def _forest(discrete: bool, rs: int) -> Any:
    cls = RandomForestClassifier if discrete else RandomForestRegressor
    return cls(n_estimators=50, min_samples_leaf=2, max_features="sqrt", n_jobs=1, random_state=rs)


def _knn(discrete: bool, rs: int) -> Any:
    return KNeighborsClassifier(n_neighbors=5) if discrete else KNeighborsRegressor(n_neighbors=5)


def _boosting(discrete: bool, rs: int) -> Any:
    if discrete:
        return HistGradientBoostingClassifier(max_iter=100, early_stopping=False, random_state=rs)
    base = HistGradientBoostingRegressor(max_iter=100, early_stopping=False, random_state=rs)
    return MultiOutputRegressor(base)


def _mlp(discrete: bool, rs: int) -> Any:
    cls = MLPClassifier if discrete else MLPRegressor
    net = cls(hidden_layer_sizes=(64, 64), max_iter=200, early_stopping=True, random_state=rs)
    return make_pipeline(StandardScaler(), net)


_LIST = (
    Family(
        "tree-3", "decision tree, depth 3 (the paper's surrogate, fitted across episodes)", _tree(3)
    ),
    Family("tree-7", "decision tree, depth 7", _tree(7)),
    Family("tree-full", "decision tree, unbounded depth", _tree(None)),
    Family("forest", "random forest, 50 trees, leaves of >= 2, sqrt features per split", _forest),
    Family("knn", "k-nearest neighbours, k = 5", _knn),
    Family("boosting", "histogram gradient boosting, 100 rounds", _boosting),
    Family("mlp", "MLP 64-64 on standardised inputs, early stopping", _mlp),
    Family(
        "sequence",
        f"random forest on the last {SEQUENCE_WINDOW} observations and actions too",
        _forest,
        window=SEQUENCE_WINDOW,
    ),
)
#: Family name -> :class:`Family`, in the order reports list them.
FAMILIES: dict[str, Family] = {f.name: f for f in _LIST}


def fit_single_threaded(model: BaseEstimator, x: np.ndarray, y: np.ndarray) -> BaseEstimator:
    """``model.fit(x, y)`` with one OpenMP thread (gradient boosting is multi-threaded).

    Two processes that each spin two OpenMP threads on two cores turned a 2 s fit into
    more than ten minutes here; one thread per process is the project's rule.
    """
    with threadpool_limits(limits=1, user_api="openmp"):
        return model.fit(x, y)


def family(name: str) -> Family:
    """The family called ``name``; unknown names are an :class:`UnknownNameError`."""
    if name not in FAMILIES:
        raise UnknownNameError(f"unknown adversary {name!r}; choose from {', '.join(FAMILIES)}")
    return FAMILIES[name]


def window_features(
    obs: np.ndarray,
    actions: np.ndarray,
    step: np.ndarray,
    window: int,
    n_actions: int | None = None,
) -> np.ndarray:
    """Inputs of a sequence-aware model: each row's observation, then its episode's last
    ``window`` observations and actions (oldest last), then the share of the window
    that exists.

    ``obs`` (N, d) and ``actions`` (N,) or (N, k) are pairs in time order, ``step``
    (N,) each pair's 0-based step within its episode (episodes lie contiguously).
    Discrete actions (``n_actions`` given) are one-hot; steps before the episode's
    start are zeros, so no row sees another episode.
    """
    obs = np.asarray(obs, dtype=np.float64)
    step = np.asarray(step)
    if obs.ndim != 2 or len(step) != len(obs) or len(actions) != len(obs):
        raise InvalidParameterError("obs (N, d), actions (N, ...) and step (N,) must align")
    if n_actions is not None:
        acts = np.zeros((len(obs), n_actions))
        acts[np.arange(len(obs)), np.asarray(actions, dtype=np.int64)] = 1.0
    else:
        acts = np.asarray(actions, dtype=np.float64).reshape(len(obs), -1)
    parts = [obs]
    lagged_acts = []
    for lag in range(1, window + 1):
        has = step >= lag
        lagged_obs = np.zeros_like(obs)
        lagged_act = np.zeros_like(acts)
        rows = np.flatnonzero(has)
        lagged_obs[rows] = obs[rows - lag]
        lagged_act[rows] = acts[rows - lag]
        parts.append(lagged_obs)
        lagged_acts.append(lagged_act)
    available = np.minimum(step, window) / max(window, 1)
    return np.hstack([*parts, *lagged_acts, available[:, None]])
