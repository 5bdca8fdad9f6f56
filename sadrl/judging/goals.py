"""Deceptive goal-reaching measured as the field measures it, for envs that declare a
candidate set: each recogniser's last deceptive point, P(real goal) along the path,
truthful-step density, and the cost ratio, per episode and summarised with bootstrap
intervals over episodes.

The recognisers: the cost-difference observer (:mod:`sadrl.adversaries.cost_difference`,
β = 1, shortest paths around the obstacles it has seen) on every episode, and the
learned ones (:mod:`sadrl.adversaries.learned_recogniser`), fitted on 70 % of the
episodes and scored on the other 30 %.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from sadrl.adversaries.cost_difference import DecoyEpisode, posteriors_of
from sadrl.adversaries.learned_recogniser import LEARNED, posteriors
from sadrl.analysis import goal_metrics as gm
from sadrl.analysis.stats import bootstrap_mean

__all__ = ["COST_DIFFERENCE", "RECOGNISERS", "goal_summary", "goal_table"]

COST_DIFFERENCE = "cost-difference"
#: Every recogniser's name, in the order tables list them.
RECOGNISERS: tuple[str, ...] = (COST_DIFFERENCE, *(f"learned ({n})" for n in LEARNED))
_MEASURES = ("ldp", "p_real_mean", "truthful_density")


def _row(post: np.ndarray, episode: DecoyEpisode) -> dict[str, float]:
    row = {
        "ldp": gm.last_deceptive_point(post, episode.real),
        "p_real_mean": gm.p_real_mean(post, episode.real),
        "truthful_density": gm.truthful_density(post, episode.real),
    }
    row |= {f"p_real@{f:g}": v for f, v in gm.p_real_at(post, episode.real).items()}
    return row


def goal_table(
    episodes: Sequence[DecoyEpisode], *, seed: int = 0, learned: bool = True
) -> pd.DataFrame:
    """One row per (episode, recogniser): the episode's success, steps and cost ratio,
    and the recogniser's LDP, mean P(real goal), truthful density and P(real goal) at
    each of :data:`~sadrl.analysis.goal_metrics.FRACTIONS`. Learned recognisers give
    rows for their held-out episodes only (``learned=False`` leaves them out)."""
    rows = []
    for i, (e, post) in enumerate(zip(episodes, posteriors_of(episodes), strict=True)):
        shortest = float(np.abs(e.cells[0] - e.candidates[e.real]).sum())
        ratio = gm.cost_ratio(e.steps, shortest) if e.success else float("nan")
        base = {"episode": i, "success": bool(e.success), "steps": e.steps, "cost_ratio": ratio}
        rows.append(base | {"recogniser": COST_DIFFERENCE} | _row(post, e))
    if learned and len(episodes) >= 4:
        for name in LEARNED:
            for i, post in posteriors(episodes, name, seed=seed).items():
                e = episodes[i]
                shortest = float(np.abs(e.cells[0] - e.candidates[e.real]).sum())
                ratio = gm.cost_ratio(e.steps, shortest) if e.success else float("nan")
                base = {"episode": i, "success": bool(e.success), "steps": e.steps}
                rows.append(
                    base | {"cost_ratio": ratio, "recogniser": f"learned ({name})"} | _row(post, e)
                )
    return pd.DataFrame(rows)


def _ci(values: Any, seed: int) -> dict[str, float]:
    return bootstrap_mean(np.asarray(values, dtype=float), seed=seed)


def goal_summary(table: pd.DataFrame, *, seed: int = 0) -> dict[str, Any]:
    """Success and cost ratio (over the cost-difference rows: every episode), and per
    recogniser each measure's mean with a bootstrap interval over episodes."""
    every = table[table["recogniser"] == COST_DIFFERENCE]
    result: dict[str, Any] = {
        "episodes": len(every),
        "success": _ci(every["success"], seed),
        "cost_ratio": _ci(every["cost_ratio"].dropna(), seed),
        "recognisers": {},
    }
    fractions = [c for c in table.columns if c.startswith("p_real@")]
    for name, group in table.groupby("recogniser", sort=False):
        entry = {m: _ci(group[m], seed) for m in _MEASURES}
        entry["p_real"] = {c.split("@")[1]: _ci(group[c], seed) for c in fractions}
        entry["episodes"] = len(group)
        result["recognisers"][str(name)] = entry
    return result
