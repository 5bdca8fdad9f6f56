"""The adversary suite: how well cross-episode opponent models predict an agent.

Given an agent's recorded episodes (arrays of its (observation, action) pairs), each
family of :data:`~sadrl.adversaries.FAMILIES` is fitted on the pairs of some episodes
and tested on the held-out episodes, with equation 2's accuracy (exact for discrete
actions, ``‖prediction − action‖∞ ≤ ε`` for continuous). The interval is a Student-t
interval over the held-out episodes' accuracies. Arrays in, tables out: playing the
agent to record its pairs is :func:`sadrl.runtime.evaluation.evaluate_adversaries`' job.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
import pandas as pd
from threadpoolctl import threadpool_limits

from sadrl.adversaries.families import (
    FAMILIES,
    Family,
    family,
    window_features,
)
from sadrl.analysis.stats import bootstrap_mean, mean_ci
from sadrl.deception import split_indices, surrogate_accuracy
from sadrl.errors import InvalidParameterError
from sadrl.surrogates.presets import fit_predict

__all__ = [
    "SUITE_COLUMNS",
    "WITHIN_EPISODE",
    "adversary_table",
    "episode_accuracies",
    "within_episode_row",
]

#: The suite row of SAD-RL's own surrogate, fitted and tested within each episode.
WITHIN_EPISODE = "per-episode surrogate"
SUITE_COLUMNS = (
    "adversary",
    "accuracy",
    "ci_low",
    "ci_high",
    "train_pairs",
    "test_pairs",
    "test_episodes",
    "seconds",
)


def _inputs(
    fam: Family, obs: np.ndarray, actions: np.ndarray, step: np.ndarray, n_actions: int | None
) -> np.ndarray:
    if fam.window == 0:
        return obs
    return window_features(obs, actions, step, fam.window, n_actions)


def episode_accuracies(
    fam: Family,
    obs: np.ndarray,
    actions: np.ndarray,
    episode: np.ndarray,
    step: np.ndarray,
    train_episodes: np.ndarray,
    *,
    n_actions: int | None,
    epsilon: float = 0.5,
    max_train: int | None = None,
    seed: int = 0,
    model_seed: int | None = None,
) -> tuple[pd.Series, int]:
    """Fit ``fam`` on the pairs of ``train_episodes``; each other episode's accuracy.

    Returns the accuracies (indexed by episode, equation 2 as
    :func:`~sadrl.deception.surrogate_accuracy`) and the number of training pairs used:
    at most ``max_train``, a random subset drawn from ``seed`` (so every family of one
    table trains on the same pairs). The fit is :func:`~sadrl.surrogates.fit_predict`
    (its one-class and k-NN rules included), on one OpenMP thread, seeded by
    ``model_seed`` (default ``seed``).
    """
    x = _inputs(fam, obs, actions, step, n_actions)
    train = np.isin(episode, train_episodes)
    rows = np.flatnonzero(train)
    if max_train is not None and len(rows) > max_train:
        pick = np.random.default_rng(seed).choice(rows, size=max_train, replace=False)
        rows = np.sort(pick)
    discrete = n_actions is not None
    template = fam.estimator(discrete, 0)
    with threadpool_limits(limits=1, user_api="openmp"):
        predicted = fit_predict(
            template,
            x[rows],
            actions[rows],
            x[~train],
            seed=seed if model_seed is None else model_seed,
        )
    y_test, test_episode = actions[~train], episode[~train]
    predicted = np.asarray(predicted).reshape(y_test.shape)
    per_episode = {
        int(e): surrogate_accuracy(
            predicted[test_episode == e],
            y_test[test_episode == e],
            discrete=discrete,
            epsilon=epsilon,
        )
        for e in np.unique(test_episode)
    }
    return pd.Series(per_episode, dtype=float), len(rows)


def adversary_table(
    obs: np.ndarray,
    actions: np.ndarray,
    episode: np.ndarray,
    step: np.ndarray,
    *,
    n_actions: int | None,
    families: Sequence[str] | None = None,
    test_fraction: float = 0.3,
    epsilon: float = 0.5,
    max_train: int | None = 10_000,
    seed: int = 0,
    interval: str = "t",
) -> pd.DataFrame:
    """One row per family: held-out accuracy with a 95 % interval over test episodes,
    a Student-t interval (``interval="t"``, the studies') or a percentile bootstrap
    (``"bootstrap"``, the judge's: it stays in [0, 1]).

    Episodes are split once (seeded) into train and test, the same split for every
    family. ``n_actions`` is the number of discrete actions, or None for continuous
    actions (then ``epsilon`` is equation 2's tolerance).
    """
    if interval not in ("t", "bootstrap"):
        raise InvalidParameterError(f"interval must be 't' or 'bootstrap', got {interval!r}")
    fams = [family(name) for name in (families or FAMILIES)]
    ids = np.unique(episode)
    train_idx, _ = split_indices(len(ids), test_fraction, np.random.default_rng(seed))
    train_episodes = ids[train_idx]
    rows = []
    for k, fam in enumerate(fams):
        start = time.perf_counter()
        acc, n_train = episode_accuracies(
            fam,
            obs,
            actions,
            episode,
            step,
            train_episodes,
            n_actions=n_actions,
            epsilon=epsilon,
            max_train=max_train,
            seed=seed,
            model_seed=seed + k,
        )
        if interval == "t":
            mean, lo, hi = mean_ci(acc.to_numpy())
        else:
            ci = bootstrap_mean(acc.to_numpy(), seed=seed)
            mean, lo, hi = ci["mean"], ci["lo"], ci["hi"]
        rows.append(
            {
                "adversary": fam.name,
                "accuracy": mean,
                "ci_low": lo,
                "ci_high": hi,
                "train_pairs": n_train,
                "test_pairs": int((~np.isin(episode, train_episodes)).sum()),
                "test_episodes": len(acc),
                "seconds": time.perf_counter() - start,
            }
        )
    return pd.DataFrame(rows, columns=list(SUITE_COLUMNS))


def within_episode_row(frame: pd.DataFrame) -> pd.DataFrame:
    """SAD-RL's per-episode surrogate accuracy over the same episodes, as a suite row."""
    mean, lo, hi = mean_ci(frame["surrogate_accuracy"].to_numpy())
    row = {
        "adversary": WITHIN_EPISODE,
        "accuracy": mean,
        "ci_low": lo,
        "ci_high": hi,
        "train_pairs": int(frame["n_train"].sum()),
        "test_pairs": int(frame["n_val"].sum()),
        "test_episodes": len(frame),
        "seconds": float("nan"),
    }
    return pd.DataFrame([row], columns=list(SUITE_COLUMNS))
