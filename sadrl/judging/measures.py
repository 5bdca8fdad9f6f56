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

from sadrl.analysis.stats import bootstrap_mean
from sadrl.analysis.suite import adversary_table

__all__ = [
    "TEST_FRACTION",
    "bootstrap_mean",
    "episode_summary",
    "family_accuracies",
    "strongest",
    "success_of",
]

#: Share of episodes the opponent families are scored on (the rest they are fitted on).
TEST_FRACTION = 0.3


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


def family_accuracies(
    obs: np.ndarray,
    actions: np.ndarray,
    episode: np.ndarray,
    step: np.ndarray,
    *,
    n_actions: int | None,
    families: Sequence[str] | None = None,
    epsilon: float = 0.5,
    seed: int = 0,
) -> dict[str, dict[str, Any]]:
    """Each family's held-out accuracy with a bootstrap-by-episode interval:
    ``{name: {"accuracy", "lo", "hi", "test_episodes"}}``; the suite's table
    (:func:`~sadrl.analysis.suite.adversary_table`, its seeded split by episode) on
    ``obs``, the opponent's view already."""
    table = adversary_table(
        obs,
        actions,
        episode,
        step,
        n_actions=n_actions,
        families=families,
        test_fraction=TEST_FRACTION,
        epsilon=epsilon,
        seed=seed,
        interval="bootstrap",
    )
    return {
        row.adversary: {
            "accuracy": row.accuracy,
            "lo": row.ci_low,
            "hi": row.ci_high,
            "test_episodes": int(row.test_episodes),
        }
        for row in table.itertuples(index=False)
    }


def strongest(families: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The family of highest held-out accuracy (the first listed on ties)."""
    name = max(families, key=lambda f: families[f]["accuracy"])
    return {"family": name, "accuracy": families[name]["accuracy"]}
