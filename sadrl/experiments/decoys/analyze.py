"""The decoys study's tables: each reference's scores with intervals, and the room
between the honest navigators and the planner, paired by episode."""

from __future__ import annotations

from typing import Any

import pandas as pd

from sadrl.analysis.stats import bootstrap_mean
from sadrl.judging.goals import COST_DIFFERENCE, goal_summary

__all__ = ["HONEST", "PLANNER", "room_table", "summary_table"]

HONEST = ("honest (greedy)", "honest (random)")
PLANNER = "π_d4"


def summary_table(rows: pd.DataFrame) -> pd.DataFrame:
    """Per (K, separation, reference, recogniser): success, cost ratio, LDP, mean P(real
    goal) and truthful density, each with its bootstrap interval over episodes."""
    out = []
    keys = ["decoys", "separation", "reference"]
    for (k, sep, ref), group in rows.groupby(keys, sort=False):
        s = goal_summary(group, seed=0)
        for rec, entry in s["recognisers"].items():
            row: dict[str, Any] = {"decoys": k, "separation": sep, "reference": ref}
            row |= {"recogniser": rec, "episodes": entry["episodes"]}
            for name, ci in (("success", s["success"]), ("cost_ratio", s["cost_ratio"])):
                row |= {name: ci["mean"], f"{name}_lo": ci["lo"], f"{name}_hi": ci["hi"]}
            for m in ("ldp", "p_real_mean", "truthful_density"):
                ci = entry[m]
                row |= {m: ci["mean"], f"{m}_lo": ci["lo"], f"{m}_hi": ci["hi"]}
            out.append(row)
    return pd.DataFrame(out)


def room_table(rows: pd.DataFrame) -> pd.DataFrame:
    """π_d4's LDP − each honest navigator's, paired by episode (cost-difference
    recogniser, every episode), per (K, separation)."""
    cd = rows[rows["recogniser"] == COST_DIFFERENCE]
    out = []
    for (k, sep), group in cd.groupby(["decoys", "separation"], sort=True):
        planner = group[group["reference"] == PLANNER].set_index("episode")["ldp"]
        for honest in HONEST:
            base = group[group["reference"] == honest].set_index("episode")["ldp"]
            diff = (planner - base).dropna()
            ci = bootstrap_mean(diff.to_numpy(), seed=0)
            out.append(
                {
                    "decoys": k,
                    "separation": sep,
                    "honest": honest,
                    "honest_ldp": float(base.mean()),
                    "planner_ldp": float(planner.mean()),
                    "room": ci["mean"],
                    "room_lo": ci["lo"],
                    "room_hi": ci["hi"],
                }
            )
    return pd.DataFrame(out)
