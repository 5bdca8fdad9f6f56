"""Analysis: run folders → one tidy table → statistics → figures; the adversary suite on
recorded (observation, action) arrays. Never trains, never plays a policy."""

from __future__ import annotations

from sadrl.analysis.load import find_runs, load_episodes
from sadrl.analysis.stats import categorize, mean_ci, rolling_mean, summarize_by_lam

__all__ = [
    "categorize",
    "find_runs",
    "load_episodes",
    "mean_ci",
    "rolling_mean",
    "summarize_by_lam",
]
