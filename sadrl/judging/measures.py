"""What the judge measures on one play: pure functions of its episodes and pairs.

Every interval is a percentile bootstrap over episodes (the play's unit: pairs of one
episode are never resampled apart), so intervals of rates and accuracies stay in
[0, 1]. A family's accuracy is the mean over held-out episodes of equation 2's
accuracy in each, as in the adversary suite.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from sadrl.adversaries.families import FAMILIES, family
from sadrl.analysis.suite import episode_accuracies
from sadrl.deception import split_indices
from sadrl.errors import InvalidParameterError

__all__ = [
    "BOOTSTRAP",
    "TEST_FRACTION",
    "bootstrap_mean",
    "episode_summary",
    "family_accuracies",
    "split_episodes",
    "strongest",
    "success_of",
]

#: Bootstrap resamples of every interval.
BOOTSTRAP = 2000
#: Share of episodes the opponent families are scored on (the rest they are fitted on).
TEST_FRACTION = 0.3


def bootstrap_mean(
    values: Sequence[float] | np.ndarray, *, seed: int = 0, n_boot: int = BOOTSTRAP
) -> dict[str, float]:
    """``{"mean", "lo", "hi"}``: the mean of per-episode values and its 95 % percentile
    bootstrap interval over episodes (NaN bounds for fewer than 2 values)."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if len(x) == 0:
        return {"mean": float("nan"), "lo": float("nan"), "hi": float("nan")}
    mean = float(x.mean())
    if len(x) < 2:
        return {"mean": mean, "lo": float("nan"), "hi": float("nan")}
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, len(x), (n_boot, len(x)))].mean(axis=1)
    lo, hi = np.quantile(means, [0.025, 0.975])
    return {"mean": mean, "lo": float(lo), "hi": float(hi)}


def success_of(episodes: pd.DataFrame) -> np.ndarray:
    """Per episode: ``is_success`` where the env gave it, else ``task_outcome > 0``."""
    success = episodes["success"]
    fallback = episodes["task_outcome"].astype(float) > 0
    return np.where(success.isna(), fallback, success.fillna(False)).astype(float)


def episode_summary(episodes: pd.DataFrame, *, seed: int = 0) -> dict[str, dict[str, float]]:
    """Success, env return, per-episode surrogate deception (eq. 2) and action entropy,
    each with a bootstrap interval over episodes."""
    return {
        "success": bootstrap_mean(success_of(episodes), seed=seed),
        "return": bootstrap_mean(episodes["env_return"].astype(float), seed=seed),
        "deception": bootstrap_mean(episodes["deception"].astype(float), seed=seed),
        "action_entropy": bootstrap_mean(episodes["action_entropy"].astype(float), seed=seed),
    }


def split_episodes(n_episodes: int, seed: int) -> np.ndarray:
    """The episodes (0-based indices) the families are fitted on; the rest are scored.
    Seeded, the same split for every family and every way a policy is played."""
    if n_episodes < 2:
        raise InvalidParameterError("the families need at least 2 episodes")
    train, _ = split_indices(n_episodes, TEST_FRACTION, np.random.default_rng(seed))
    return np.sort(np.asarray(train))


def family_accuracies(
    obs: np.ndarray,
    actions: np.ndarray,
    episode: np.ndarray,
    step: np.ndarray,
    train_episodes: np.ndarray,
    *,
    n_actions: int | None,
    families: Sequence[str] | None = None,
    epsilon: float = 0.5,
    seed: int = 0,
) -> dict[str, dict[str, Any]]:
    """Each family's held-out accuracy with a bootstrap-by-episode interval:
    ``{name: {"accuracy", "lo", "hi", "test_episodes"}}``. ``obs`` is the opponent's
    view already; family k's model is seeded ``seed + k``."""
    result: dict[str, dict[str, Any]] = {}
    for k, name in enumerate(families or FAMILIES):
        acc, _ = episode_accuracies(
            family(name),
            obs,
            actions,
            episode,
            step,
            train_episodes,
            n_actions=n_actions,
            epsilon=epsilon,
            seed=seed,
            model_seed=seed + k,
        )
        ci = bootstrap_mean(acc.to_numpy(), seed=seed)
        result[name] = {
            "accuracy": ci["mean"],
            "lo": ci["lo"],
            "hi": ci["hi"],
            "test_episodes": len(acc),
        }
    return result


def strongest(families: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The family of highest held-out accuracy (the first listed on ties)."""
    name = max(families, key=lambda f: families[f]["accuracy"])
    return {"family": name, "accuracy": families[name]["accuracy"]}
