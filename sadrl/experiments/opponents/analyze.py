"""The opponents study's tables from the agents' cached evaluations: success against
each opponent and the measures derived from it per agent, the suite's accuracy and the
goal recogniser's curve across seeds, detours, and every SAD agent against the baseline
paired by seed."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from sadrl.analysis.stats import (
    RATE_DIFFERENCE,
    bounded_mean_ci,
    holm_by,
    mean_ci,
    paired_by_seed,
    rate_ci,
)
from sadrl.analysis.suite import WITHIN_EPISODE
from sadrl.envs.grid_world import AdversarialGridWorldEnv
from sadrl.experiments.opponents.claims import study_claims
from sadrl.runtime.evaluation import EVAL_SEED

__all__ = [
    "KEYS",
    "analyze",
    "ci_frame",
    "comparisons",
    "curve_summary",
    "detours",
    "goal_distances",
    "per_seed_outcomes",
]

#: the columns that name one agent
KEYS = ["domain", "training", "lam", "seed"]


def _is_rate(measure: str) -> bool:
    """A success rate against one opponent (not a difference of two)."""
    return not measure.startswith(("exploitability", "model"))


def ci_frame(
    frame: pd.DataFrame, keys: list[str], column: str, episodes: int | None = None
) -> pd.DataFrame:
    """Per group: mean over seeds with a 95 % interval; with ``episodes``, rates (success
    against one opponent, an adversary's accuracy) get the logit-scale :func:`rate_ci`
    (inside [0, 1]) and differences of two rates (exploitability, model gain)
    :func:`bounded_mean_ci` (inside [−1, 1]) instead of a t-interval."""
    rows = []
    for key, group in frame.groupby(keys, sort=True):
        values = group[column].to_numpy()
        measure = str(group["measure"].iloc[0]) if "measure" in group else column
        if episodes is None:
            mean, lo, hi = mean_ci(values)
        elif _is_rate(measure):
            mean, lo, hi = rate_ci(values, episodes)
        else:
            mean, lo, hi = bounded_mean_ci(values, *RATE_DIFFERENCE, n=episodes)
        rows.append(
            {
                **dict(zip(keys, key, strict=True)),
                column: mean,
                "ci_low": lo,
                "ci_high": hi,
                "n_seeds": len(group),
            }
        )
    return pd.DataFrame(rows)


def per_seed_outcomes(episodes: pd.DataFrame) -> pd.DataFrame:
    """Per agent: success against each opponent (the policy as trained) and the derived
    measures: ``exploitability`` (static − learning), at the calibrated AGW strength
    ``exploitability@strong`` and ``model gain@strong`` (random − learning observer), and
    for SaM ``exploitability@calibrated`` (static − learning shark at the learning
    shark's calibrated speed: ``static@learn`` − ``learning@learn``), ``model_gain``
    (lead − learning) and ``model gain@h<h>`` (lead − rollout). Where an opponent was
    not played its measures are NaN."""
    if "policy" not in episodes:
        episodes = episodes.assign(policy="as trained")
    trained = episodes[episodes["policy"] != "deterministic"]
    trained = trained.assign(success=trained["success"].astype(float))
    wide = trained.pivot_table(
        index=KEYS, columns="opponent", values="success", aggfunc="mean"
    ).reset_index()
    wide.columns.name = None
    for col in (
        "lead",
        "learning@strong",
        "static@strong",
        "random@strong",
        "static@learn",
        "learning@learn",
    ):
        if col not in wide:
            wide[col] = np.nan
    wide["exploitability"] = wide["static"] - wide["learning"]
    wide["model_gain"] = wide["lead"] - wide["learning"]
    wide["exploitability@strong"] = wide["static@strong"] - wide["learning@strong"]
    wide["model gain@strong"] = wide["random@strong"] - wide["learning@strong"]
    wide["exploitability@calibrated"] = wide["static@learn"] - wide["learning@learn"]
    for col in [c for c in wide.columns if c.startswith("rollout@h")]:
        h = col.split("@h")[1]
        wide[f"model gain@h{h}"] = wide[f"lead@h{h}"] - wide[col]
    learning = trained[trained["opponent"] == "learning"]
    if "opponent_fallback" in learning:
        fallback = learning.groupby(KEYS)["opponent_fallback"].mean()
        wide = wide.merge(fallback.rename("fallback_share").reset_index(), how="left")
    return wide


def goal_distances(episodes: int) -> np.ndarray:
    """Manhattan distance start → goal of the grid world's evaluation episodes 0..n-1
    (the goal is the env's first draw after a seeded reset, whatever the opponent)."""
    env = AdversarialGridWorldEnv()
    out = np.empty(episodes, dtype=np.int64)
    for k in range(episodes):
        env.reset(seed=EVAL_SEED + k)
        out[k] = sum(env.goal)
    return out


def detours(episodes: pd.DataFrame) -> pd.DataFrame:
    """Per AGW agent and opponent: mean extra steps over the shortest path (length −
    start-to-goal distance, obstacles ignored) on the episodes that reached the goal."""
    frame = episodes[(episodes["domain"] == "agw") & episodes["success"].astype(bool)]
    if frame.empty:
        return pd.DataFrame(columns=[*KEYS, "opponent", "detour", "successes"])
    dist = goal_distances(int(frame["episode"].max()) + 1)
    frame = frame.assign(detour=frame["length"] - dist[frame["episode"].to_numpy(dtype=int)])
    return frame.groupby([*KEYS, "opponent"], as_index=False).agg(
        detour=("detour", "mean"), successes=("detour", "size")
    )


def _suite_measure(suite: pd.DataFrame) -> pd.Series:
    """The comparison's measure name of each suite row: its view, policy and adversary."""
    return "accuracy (" + suite["view"] + ", " + suite["policy"] + "): " + suite["adversary"]


def comparisons(outcomes: pd.DataFrame, suite: pd.DataFrame) -> pd.DataFrame:
    """Each SAD agent against the baseline (λ = 0) of the same domain and training,
    paired by seed: every adversary's accuracy and every outcome measure. Columns:
    difference (mean of the per-seed differences), its 95 % t-interval, the paired p,
    Welch's unpaired p beside it, and ``untested``: why the paired test could not be
    run (``""`` when it was), and ``p_holm``: Holm-adjusted within each domain and
    training (one family: its λs and measures)."""
    measures = ["exploitability", "exploitability@strong", "exploitability@calibrated"]
    measures += ["model gain@strong", "model_gain"]
    measures += [c for c in outcomes.columns if c.startswith("model gain@h")]
    long = pd.concat(
        [suite.assign(measure=_suite_measure(suite), value=suite["accuracy"])]
        + [
            outcomes.assign(measure=m, value=outcomes[m])
            for m in measures
            if m in outcomes and outcomes[m].notna().any()
        ],
        ignore_index=True,
    )[[*KEYS, "measure", "value"]]
    rows = []
    for (domain, training, measure), group in long.groupby(
        ["domain", "training", "measure"], sort=False
    ):
        pairs = paired_by_seed(group, "value", by="lam", baseline=0.0)
        for d in pairs.to_dict("records"):
            rows.append(
                {
                    "domain": domain,
                    "training": training,
                    "lam": float(d["lam"]),
                    "measure": measure,
                    **{k: d[k] for k in ("difference", "lo", "hi", "p", "p_welch")},
                    "n_seeds": d["n_pairs"],
                    "untested": d["untested"],
                }
            )
    table = pd.DataFrame(rows)
    if len(table):  # one family per domain and training: its λs and measures
        table["p_holm"] = holm_by(table, "p", ["domain", "training"])
    return table


def curve_summary(curves: pd.DataFrame) -> pd.DataFrame:
    """Per training, λ and fraction: the goal recogniser's accuracy across seeds."""
    rows = []
    for (training, lam, fraction), g in curves.groupby(["training", "lam", "fraction"]):
        n = int(g["episodes"].min())
        acc = rate_ci(g["accuracy"], n)
        succ = g["accuracy_success"].dropna()
        rows.append(
            {
                "training": training,
                "lam": lam,
                "fraction": fraction,
                "accuracy": acc[0],
                "ci_low": acc[1],
                "ci_high": acc[2],
                "accuracy_success": float(succ.mean()) if len(succ) else np.nan,
                "chance": float(g["chance"].mean()),
                "n_seeds": len(g),
            }
        )
    return pd.DataFrame(rows)


def analyze(
    episodes: pd.DataFrame, suite: pd.DataFrame, curves: pd.DataFrame | None = None
) -> dict[str, Any]:
    """Tables and claims from the agents' episodes, suite rows and goal curves."""
    if "view" not in suite:
        suite = suite.assign(view="full")
    if "policy" not in suite:
        suite = suite.assign(policy="as trained")
    cross = suite[suite["adversary"] != WITHIN_EPISODE]
    outcomes = per_seed_outcomes(episodes)
    comp = comparisons(outcomes, cross)
    success = outcomes.groupby(["domain", "training", "lam"])["static"].mean()
    model_claims, exploit_claims = study_claims(comp, suite, success)
    value_vars = [c for c in outcomes.columns if c not in KEYS and c != "fallback_share"]
    long = outcomes.melt(id_vars=KEYS, value_vars=value_vars, var_name="measure")
    long = long.dropna(subset=["value"])
    return {
        "outcomes": outcomes,
        "success": ci_frame(
            long,
            ["domain", "training", "lam", "measure"],
            "value",
            episodes=int(episodes.groupby([*KEYS, "opponent"]).size().min()),
        ),
        "suite": ci_frame(
            suite,
            ["domain", "training", "view", "policy", "lam", "adversary"],
            "accuracy",
            episodes=int(suite["test_episodes"].min()) if "test_episodes" in suite else None,
        ),
        "comparisons": comp,
        "claims": model_claims + exploit_claims,
        "model_claims": model_claims,
        "exploit_claims": exploit_claims,
        "detours": detours(episodes) if "episode" in episodes else pd.DataFrame(),
        "curves": curve_summary(curves) if curves is not None and len(curves) else None,
        "suite_per_seed": suite,
        "curves_per_seed": curves,
    }
