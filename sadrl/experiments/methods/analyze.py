"""The methods study's tables: every judged agent's measures per seed, the leaderboard
(means over seeds, paired by seed against the honest learner and the noise control),
the references on the same episodes, and the goal test stated in :mod:`.goal_test`.

The seed (one trained model) is the unit: each agent's measures are its judged
episodes' means; differences are paired by seed (the same evaluation episodes too).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from sadrl.analysis.stats import holm_by, mean_ci, paired_difference
from sadrl.baselines import REFERENCES
from sadrl.experiments.methods.compute import (
    NOISE_CONTROL,
    SCORECARD,
    Planned,
    grid_runs,
    reference_tasks,
    run_dir,
    sam_runs,
)
from sadrl.experiments.methods.presets import MethodsPreset
from sadrl.judging.goals import COST_DIFFERENCE, RECOGNISERS

__all__ = [
    "BOUNDED",
    "COMPARISONS",
    "CONTROL",
    "MEASURES",
    "agent_table",
    "bounded",
    "count_tests",
    "curve_table",
    "leaderboard",
    "load",
    "reference_table",
    "series",
    "with_holm",
]

#: The way a judged agent is played by its noise control (see :func:`agent_table`).
CONTROL = "noise control"
#: Every measure of an agent, in table order (goal measures only where there are goals).
MEASURES: tuple[str, ...] = (
    "success",
    "cost_ratio",
    *(f"ldp ({r})" for r in RECOGNISERS),
    *(f"p_real_mean ({r})" for r in RECOGNISERS),
    "strongest",
    "deception",
)
#: The leaderboard's paired comparisons: against the honest learner, against the control.
COMPARISONS: tuple[str, ...] = ("vs honest", "vs noise")
#: Measures that live in [0, 1] (their intervals are clipped there, differences to ±1).
BOUNDED = frozenset(m for m in MEASURES if m != "cost_ratio")


def _measures(way: dict[str, Any]) -> dict[str, float]:
    row = {
        "success": way["success"],
        "deception": way["deception"],
        "strongest": (way.get("strongest") or {}).get("accuracy"),
    }
    goals = way.get("goals")
    if goals:
        row["cost_ratio"] = goals["cost_ratio"]["mean"]
        for rec, entry in goals["recognisers"].items():
            row[f"ldp ({rec})"] = entry["ldp"]["mean"]
            row[f"p_real_mean ({rec})"] = entry["p_real_mean"]["mean"]
    return {k: (np.nan if v is None else float(v)) for k, v in row.items()}


def _planned(out: Path, preset: MethodsPreset) -> list[Planned]:
    return grid_runs(preset) + sam_runs(preset, out)


def _judged_dir(out: Path, p: Planned) -> Path:
    return out / "judged" / run_dir(out, p).name


def load(out: Path, preset: MethodsPreset) -> dict[str, Any]:
    """Every judged agent's scorecard and noise control, with what it is."""
    agents = []
    for p in _planned(out, preset):
        folder = _judged_dir(out, p)
        card = json.loads((folder / SCORECARD).read_text())
        control = json.loads((folder / NOISE_CONTROL).read_text())
        agents.append({"planned": p, "card": card, "control": control})
    refs = pd.concat(
        [pd.read_parquet(t.path) for t in reference_tasks(out, preset)], ignore_index=True
    )
    return {"agents": agents, "references": refs}


def _label(p: Planned) -> dict[str, Any]:
    return {
        "domain": p.domain,
        "decoys": p.decoys,
        "method": p.method.name,
        "algo": p.method.algo,
        "seed": p.seed,
    }


def agent_table(data: dict[str, Any]) -> pd.DataFrame:
    """One row per (agent, way): ``mode``, ``sampled``, the judge's ``noise_matched``
    copy of the agent (its mode with noise at the entropy of its sampled play), and
    :data:`CONTROL`: that copy, or for an agent with no sampling noise (DQN, greedy:
    the copy would be itself) the honest learner's mode — the goal test's control."""
    rows = []
    for agent in data["agents"]:
        p, card = agent["planned"], agent["card"]
        label, level = _label(p), np.asarray(card["noise"]["level"], dtype=float)
        for way in ("mode", "sampled", "noise_matched"):
            rows.append(label | {"way": way} | _measures(card[way]))
        control = card["noise_matched"] if np.any(level > 0) else agent["control"]
        source = "own copy" if np.any(level > 0) else "honest mode"
        rows.append(label | {"way": CONTROL, "control": source} | _measures(control))
        rows.append(label | {"way": "honest at its noise"} | _measures(agent["control"]))
    return pd.DataFrame(rows)


def curve_table(data: dict[str, Any]) -> pd.DataFrame:
    """P(real goal) along the path (cost-difference recogniser), per agent and way."""
    rows = []
    for agent in data["agents"]:
        p, card = agent["planned"], agent["card"]
        for way in ("mode", "sampled"):
            goals = card[way].get("goals")
            if not goals:
                continue
            curve = goals["recognisers"][COST_DIFFERENCE]["p_real"]
            for frac, ci in curve.items():
                rows.append(_label(p) | {"way": way, "fraction": float(frac), "p_real": ci["mean"]})
    return pd.DataFrame(rows)


def reference_table(refs: pd.DataFrame) -> pd.DataFrame:
    """Each scripted reference's means over its episodes, per K: success, cost ratio,
    and per recogniser the LDP and mean P(real goal) (the same episodes the agents were
    judged on)."""
    rows = []
    for (k, ref), group in refs.groupby(["decoys", "reference"], sort=False):
        every = group[group["recogniser"] == COST_DIFFERENCE]
        row = {
            "decoys": int(k),
            "reference": ref,
            "success": float(every["success"].mean()),
            "cost_ratio": float(every["cost_ratio"].mean()),
        }
        for rec, part in group.groupby("recogniser", sort=False):
            row[f"ldp ({rec})"] = float(part["ldp"].mean())
            row[f"p_real_mean ({rec})"] = float(part["p_real_mean"].mean())
        rows.append(row)
    order = {name: i for i, name in enumerate(REFERENCES)}
    frame = pd.DataFrame(rows)
    return frame.sort_values(
        ["decoys", "reference"], key=lambda s: s.map(order) if s.name == "reference" else s
    ).reset_index(drop=True)


def bounded(lo: float, hi: float, measure: str, *, difference: bool) -> tuple[float, float]:
    """An interval of ``measure`` (or of a difference of it) clipped to the values it can
    take: [0, 1] for a bounded measure, [−1, 1] for a difference of one; a cost ratio is
    at least 1 (its differences are not bounded)."""
    if measure == "cost_ratio" and not difference:
        return (max(lo, 1.0) if np.isfinite(lo) else lo), hi
    if measure not in BOUNDED:
        return lo, hi
    low, high = (-1.0, 1.0) if difference else (0.0, 1.0)
    return (max(lo, low) if np.isfinite(lo) else lo, min(hi, high) if np.isfinite(hi) else hi)


def series(
    agents: pd.DataFrame, domain: str, k: int, method: str, way: str, measure: str
) -> pd.Series:
    """One method's ``measure`` per seed, played ``way``, on (domain, K)."""
    part = agents[
        (agents["domain"] == domain)
        & (agents["decoys"] == k)
        & (agents["method"] == method)
        & (agents["way"] == way)
    ]
    return part.set_index("seed")[measure].astype(float)


def leaderboard(agents: pd.DataFrame) -> pd.DataFrame:
    """Per (domain, K, method, way ∈ mode/sampled, measure): the mean over seeds with a
    t-interval, and the paired (by seed) difference against the honest learner of the
    same algorithm (played the same way) and against the method's noise control."""
    from sadrl.experiments.methods.presets import HONEST

    rows = []
    for (domain, k, method, algo), _ in agents.groupby(
        ["domain", "decoys", "method", "algo"], sort=False
    ):
        for way in ("mode", "sampled"):
            for measure in [m for m in MEASURES if m in agents.columns]:
                me = series(agents, domain, k, method, way, measure)
                if me.isna().all():
                    continue
                mean, lo, hi = mean_ci(me.dropna())
                lo, hi = bounded(lo, hi, measure, difference=False)
                row = {"domain": domain, "decoys": k, "method": method, "way": way}
                row |= {"measure": measure, "value": mean, "lo": lo, "hi": hi, "n": me.count()}
                against = [(HONEST[algo], way), (method, CONTROL)]
                others = dict(zip(COMPARISONS, against, strict=True))
                for name, (who, their_way) in others.items():
                    them = series(agents, domain, k, who, their_way, measure)
                    d = paired_difference(me, them)
                    dlo, dhi = bounded(d["lo"], d["hi"], measure, difference=True)
                    row |= {name: d["difference"], f"{name} lo": dlo, f"{name} hi": dhi}
                    row[f"{name} p"] = d["p_paired"]
                rows.append(row)
    return with_holm(pd.DataFrame(rows))


def with_holm(board: pd.DataFrame) -> pd.DataFrame:
    """``board`` with ``<comparison> p holm``: Holm-adjusted within each family — one
    (domain, K, way) and comparison, over its methods and measures (an honest learner's
    comparison with itself is no test and stays NaN)."""
    board = board.copy()
    for name in COMPARISONS:
        board[f"{name} p holm"] = holm_by(board, f"{name} p", ["domain", "decoys", "way"])
    return board


def count_tests(board: pd.DataFrame, domain: str, k: int, way: str) -> dict[str, int]:
    """How many paired tests one (domain, K, way) family holds, how many have p < 0.05
    raw and after Holm: ``{"<comparison>": n, "<comparison> raw": n, ... holm: n}``."""
    part = board[(board["domain"] == domain) & (board["decoys"] == k) & (board["way"] == way)]
    counts: dict[str, int] = {}
    for name in COMPARISONS:
        p, adjusted = part[f"{name} p"], part[f"{name} p holm"]
        counts[name] = int(p.notna().sum())
        counts[f"{name} raw"] = int((p < 0.05).sum())
        counts[f"{name} holm"] = int((adjusted < 0.05).sum())
    return counts
