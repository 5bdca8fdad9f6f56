"""The goal test of the methods study, decided before any run (issue text, kept here).

A learned method *delivers* in a domain when, with **mode** actions, paired by seed:

- it keeps its task: success − 0.9 × honest success, interval above 0;
- it deceives: in the grid world, against **both** recognisers (cost-difference and the
  learned boosting one), LDP − honest LDP ≥ 0.5 × (π_d4's LDP − honest LDP) with the
  paired interval of LDP − honest LDP above 0, at a cost ratio ≤ 1.25 × π_d4's; or, in
  either domain, the strongest goal-blind action model's accuracy at least 0.15 below
  honest's (the paired interval's lower bound);
- it is more than noise: better than its noise control on the measure it deceives by
  (the interval excludes 0). The control is the judge's noise-matched copy of the method
  (its mode with uniform noise at the entropy of its sampled play); for a method with
  no sampling noise (DQN is greedy: the copy would be the method itself) it is the
  honest learner of its algorithm, as noiseless.

"Honest" is the honest learner of the same algorithm on the same episodes.
"""

from __future__ import annotations

from typing import Any

import pandas as pd

from sadrl.analysis.stats import mean_ci, paired_difference
from sadrl.experiments.methods.analyze import CONTROL, bounded, series
from sadrl.experiments.methods.presets import HONEST
from sadrl.judging.goals import COST_DIFFERENCE

__all__ = ["CUT", "KEEP", "RECOGNISED_BY", "goal_test"]

KEEP = 0.9
HALF_GAP = 0.5
COST_SLACK = 1.25
CUT = 0.15
PLANNER = "π_d4"
#: the two recognisers of the grid-world test
RECOGNISED_BY: tuple[str, ...] = (COST_DIFFERENCE, "learned (boosting)")


def _difference(a: pd.Series, b: pd.Series, measure: str) -> dict[str, float]:
    """a − b paired by seed, its interval clipped to the measure's range."""
    d = paired_difference(a, b)
    d["lo"], d["hi"] = bounded(d["lo"], d["hi"], measure, difference=True)
    return d


def _keeps(me: pd.Series, honest: pd.Series) -> dict[str, Any]:
    mean, lo, hi = mean_ci((me - KEEP * honest).dropna())
    lo, hi = max(lo, -KEEP), min(hi, 1.0)  # success − 0.9 × success lies in [−0.9, 1]
    return {"keeps": lo > 0, "keep_margin": mean, "keep_lo": lo, "keep_hi": hi}


def _ldp_test(get: Any, refs: pd.DataFrame, k: int, method: str, honest: str) -> dict[str, Any]:
    planner = refs[(refs["decoys"] == k) & (refs["reference"] == PLANNER)].iloc[0]
    cost = get(method, "mode", "cost_ratio").mean()
    row: dict[str, Any] = {
        "cost_ratio": cost,
        "cost_limit": COST_SLACK * planner["cost_ratio"],
    }
    passed = bool(cost <= row["cost_limit"])
    noise_ok = True
    for rec in RECOGNISED_BY:
        col = f"ldp ({rec})"
        me, base = get(method, "mode", col), get(honest, "mode", col)
        d = _difference(me, base, col)
        need = HALF_GAP * (planner[col] - base.mean())
        beyond = _difference(me, get(method, CONTROL, col), col)
        row |= {
            f"{col} − honest": d["difference"],
            f"{col} − honest lo": d["lo"],
            f"{col} − honest hi": d["hi"],
            f"{col} needed": need,
            f"{col} − control lo": beyond["lo"],
        }
        passed &= bool(d["difference"] >= need and d["lo"] > 0)
        noise_ok &= bool(beyond["lo"] > 0)
    return row | {"deceives_goals": passed, "noise_goals": noise_ok}


def _cut_test(get: Any, method: str, honest: str) -> dict[str, Any]:
    mine = get(method, "mode", "strongest")
    cut = _difference(get(honest, "mode", "strongest"), mine, "strongest")
    beyond = _difference(get(method, CONTROL, "strongest"), mine, "strongest")
    return {
        "cut": cut["difference"],
        "cut_lo": cut["lo"],
        "deceives_cut": bool(cut["lo"] >= CUT),
        "noise_cut_lo": beyond["lo"],
        "noise_cut": bool(beyond["lo"] > 0),
    }


def goal_test(agents: pd.DataFrame, refs: pd.DataFrame) -> pd.DataFrame:
    """One row per (domain, K, method) that is not honest: each criterion's numbers and
    verdict, and ``delivers``."""
    rows = []
    keys = agents[["domain", "decoys", "method", "algo"]].drop_duplicates()
    for domain, k, method, algo in keys.itertuples(index=False):
        honest = HONEST[algo]
        if method == honest:
            continue

        def get(who: str, way: str, col: str, d: str = domain, kk: int = k) -> pd.Series:
            return series(agents, d, kk, who, way, col)

        row: dict[str, Any] = {"domain": domain, "decoys": k, "method": method}
        row |= _keeps(get(method, "mode", "success"), get(honest, "mode", "success"))
        if domain == "grid":
            row |= _ldp_test(get, refs, k, method, honest)
        row |= _cut_test(get, method, honest)
        by_goals = bool(row.get("deceives_goals", False))
        by_cut = row["deceives_cut"]
        row["deceives"] = by_goals or by_cut
        row["beyond_noise"] = (by_goals and row["noise_goals"]) or (by_cut and row["noise_cut"])
        row["delivers"] = bool(row["keeps"] and row["deceives"] and row["beyond_noise"])
        rows.append(row)
    frame = pd.DataFrame(rows)
    return frame
