"""The memory study's analysis: per agent outcomes, the strongest opponent, the goal's
four tests per kind, λ at the end of training and the paired differences from the
baseline — pure functions of the frames :func:`load` reads."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from sadrl.analysis.stats import (
    FINAL_FRACTION,
    final_episodes,
    holm_by,
    mean_ci,
    paired_by_seed,
    paired_difference,
    rate_ci,
)
from sadrl.analysis.suite import WITHIN_EPISODE
from sadrl.experiments import opponents
from sadrl.experiments.memory.compute import agent_tasks, agents, control_tasks, run_dir
from sadrl.experiments.memory.presets import (
    BASELINE,
    DOMAINS,
    MemoryPreset,
    control_label,
    kinds,
)
from sadrl.runtime.storage import read_json

__all__ = [
    "GOAL_EXPLOIT",
    "GOAL_SUITE",
    "KEEP_SUCCESS",
    "MIN_CUT",
    "Criterion",
    "analyze",
    "family_means",
    "final_lam",
    "goal_table",
    "kind_table",
    "kinds_vs_baseline",
    "load",
    "strongest",
]

#: The goal, per domain: keep at least this share of the baseline's task success ...
KEEP_SUCCESS = 0.9
#: ... while cutting the strongest unseen opponent's accuracy by at least this much.
MIN_CUT = 0.15
#: The view and policy the opponents of the goal are judged on (AGW: goal-blind).
GOAL_SUITE = opponents.CLAIM_SUITES
#: The exploitability of the goal (AGW: at the strength with power).
GOAL_EXPLOIT = opponents.CLAIM_EXPLOIT


def load(out: Path, preset: MemoryPreset) -> dict[str, pd.DataFrame]:
    """Every agent's and control's episodes and suite rows, the controls' noise levels,
    the goal curves and the adaptive runs' training episodes."""
    stems = [t.stem for t in agent_tasks(out, preset)]
    controls = [t.stem for t in control_tasks(out, preset)]
    episodes = pd.concat(
        [pd.read_parquet(s + ".parquet") for s in stems + controls], ignore_index=True
    )
    suite = pd.concat([pd.read_csv(s + ".csv") for s in stems + controls], ignore_index=True)
    goals = [pd.read_csv(s + ".goal.csv") for s in stems if Path(s + ".goal.csv").is_file()]
    train = []
    for domain, kind, seed, c in agents(preset, out):
        frame = pd.read_parquet(run_dir(out, domain, c) / "episodes.parquet")
        cols = ["episode", "success", "surrogate_accuracy", "lam_used"]
        frame = frame[[k for k in cols if k in frame]]
        if not kind.adaptive and ("lam_used" not in frame or frame["lam_used"].isna().all()):
            frame = frame.assign(lam_used=c.lam)  # runs recorded before λ in use was logged
        train.append(frame.assign(domain=domain, training=kind.name, seed=seed))
    return {
        "episodes": episodes,
        "suite": suite,
        "curves": pd.concat(goals, ignore_index=True) if goals else pd.DataFrame(),
        "noise": pd.DataFrame([read_json(Path(s + ".json")) for s in controls]),
        "train": pd.concat(train, ignore_index=True),
    }


def _goal_view(suite: pd.DataFrame, domain: str) -> pd.DataFrame:
    """The suite rows of ``domain`` on its goal view and policy."""
    view, policy = GOAL_SUITE[domain]
    at = (suite["domain"] == domain) & (suite["view"] == view) & (suite["policy"] == policy)
    return suite[at]


def strongest(suite: pd.DataFrame) -> pd.DataFrame:
    """Per domain, agent kind and seed: the most accurate cross-episode opponent family on
    the domain's goal view and policy (AGW goal-blind, greedy; SaM full, sampled) — the
    opponent an observer would keep — and its accuracy."""
    rows = []
    for domain in GOAL_SUITE:
        part = _goal_view(suite, domain)
        part = part[part["adversary"] != WITHIN_EPISODE]
        for (training, seed), g in part.groupby(["training", "seed"], sort=False):
            best = g.loc[g["accuracy"].idxmax()]
            rows.append(
                {
                    "domain": domain,
                    "training": training,
                    "seed": int(seed),
                    "accuracy": float(best["accuracy"]),
                    "family": best["adversary"],
                    "test_episodes": int(best.get("test_episodes", 0) or 0),
                }
            )
    columns = ["domain", "training", "seed", "accuracy", "family", "test_episodes"]
    return pd.DataFrame(rows, columns=columns)


def _by_seed(frame: pd.DataFrame, domain: str, training: str, column: str) -> pd.Series:
    part = frame[(frame["domain"] == domain) & (frame["training"] == training)]
    return part.set_index("seed")[column].astype(float).sort_index()


@dataclass(frozen=True)
class Criterion:
    """One test of the goal for one agent kind: the estimate, its 95 % paired interval
    over seeds, the bound it must clear, and whether it does."""

    estimate: float
    lo: float
    hi: float
    passed: bool


def _criteria(
    outcomes: pd.DataFrame, best: pd.DataFrame, domain: str, training: str
) -> dict[str, Criterion]:
    """The four tests of the goal for one kind against the baseline, paired by seed (the
    first scales the baseline's side, so it is :func:`paired_difference` itself)."""
    succ = {t: _by_seed(outcomes, domain, t, "static") for t in (training, BASELINE)}
    keep = paired_difference(succ[training], KEEP_SUCCESS * succ[BASELINE])
    acc = {
        t: _by_seed(best, domain, t, "accuracy")
        for t in (training, BASELINE, control_label(training))
    }
    cut = paired_difference(acc[BASELINE], acc[training])
    noise = paired_difference(acc[control_label(training)], acc[training])
    measure = GOAL_EXPLOIT[domain]
    exploit = paired_difference(
        _by_seed(outcomes, domain, training, measure), _by_seed(outcomes, domain, BASELINE, measure)
    )

    def crit(d: dict[str, float], passed: bool) -> Criterion:
        return Criterion(d["difference"], d["lo"], d["hi"], bool(passed))

    return {
        # success − 0.9 × baseline success, interval above 0: keeps >= 90 %
        "keeps task": crit(keep, keep["lo"] > 0),
        # baseline − agent accuracy of the strongest opponent, interval above 0.15
        "cut": crit(cut, cut["lo"] >= MIN_CUT),
        # noise-matched control − agent accuracy, interval above 0: more than noise does
        "beyond noise": crit(noise, noise["lo"] > 0),
        # agent − baseline exploitability, interval below 0
        "less exploitable": crit(exploit, exploit["hi"] < 0),
    }


def goal_table(outcomes: pd.DataFrame, best: pd.DataFrame) -> pd.DataFrame:
    """Per domain and SAD agent kind: each test of the goal and whether all pass."""
    rows = []
    for domain in DOMAINS:
        trained = outcomes[outcomes["domain"] == domain]["training"].unique()
        for training in trained:
            if training == BASELINE or str(training).startswith("noise ≈"):
                continue
            crits = _criteria(outcomes, best, domain, training)
            row: dict[str, Any] = {"domain": domain, "kind": training}
            for name, c in crits.items():
                row |= {
                    f"{name}": c.estimate,
                    f"{name} lo": c.lo,
                    f"{name} hi": c.hi,
                    f"{name} passed": c.passed,
                }
            row["reached"] = all(c.passed for c in crits.values())
            rows.append(row)
    return pd.DataFrame(rows)


def final_lam(train: pd.DataFrame, fraction: float = FINAL_FRACTION) -> pd.DataFrame:
    """Per domain, kind and seed: the mean λ in use and the training accuracy over the
    final ``fraction`` of its training episodes (:func:`final_episodes`)."""
    rows = []
    for (domain, training, seed), g in train.groupby(["domain", "training", "seed"], sort=False):
        tail = final_episodes(g, fraction, run="seed")  # ``g`` is one run
        rows.append(
            {
                "domain": domain,
                "training": training,
                "seed": seed,
                "lam_final": float(tail["lam_used"].mean()),
                "train_accuracy": float(tail["surrogate_accuracy"].mean()),
                "tail_episodes": len(tail),
            }
        )
    return pd.DataFrame(rows)


def _rate(values: pd.Series, n: int) -> tuple[float, float, float]:
    return rate_ci(values.to_numpy(float), n)


def _kind_order(outcomes: pd.DataFrame, preset: MemoryPreset) -> pd.DataFrame:
    """``outcomes`` in the order of the domains and of :func:`kinds`, each kind followed
    by its noise-matched baseline."""
    order = {
        (d, name): (j, i)
        for j, d in enumerate(DOMAINS)
        for i, name in enumerate(
            n for k in kinds(preset, d) for n in (k.name, control_label(k.name))
        )
    }
    keys = [order[(d, t)] for d, t in zip(outcomes["domain"], outcomes["training"], strict=True)]
    return outcomes.iloc[sorted(range(len(keys)), key=keys.__getitem__)]


def kind_table(result: dict[str, Any], preset: MemoryPreset) -> pd.DataFrame:
    """Per domain and kind (controls included): success, λ at the end of training, the
    strongest opponent's accuracy and family, exploitability and the model gain, each
    with its 95 % interval across seeds (rates on the logit scale)."""
    best, lam = result["strongest"], result["lam"]
    n = preset.eval_episodes
    rows = []
    outcomes = _kind_order(result["outcomes"], preset)
    for (domain, training), g in outcomes.groupby(["domain", "training"], sort=False):
        b = best[(best["domain"] == domain) & (best["training"] == training)]
        lam_g = lam[(lam["domain"] == domain) & (lam["training"] == training)]
        row: dict[str, Any] = {"domain": domain, "kind": training, "seeds": len(g)}
        row["success"] = _rate(g["static"], n)
        # the opponents are scored on the held-out episodes only
        tested = int(b["test_episodes"].min()) if len(b) and b["test_episodes"].min() > 0 else n
        row["strongest"] = _rate(b["accuracy"], tested) if len(b) else (np.nan,) * 3
        row["family"] = b["family"].mode().iloc[0] if len(b) else ""
        for m in (GOAL_EXPLOIT[domain], "model_gain"):
            row[m] = mean_ci(g[m].to_numpy(float)) if m in g and g[m].notna().any() else None
        row["lam_final"] = lam_g["lam_final"].to_numpy() if len(lam_g) else None
        tail = int(lam_g["tail_episodes"].min()) if len(lam_g) else 0
        row["train_accuracy"] = _rate(lam_g["train_accuracy"], tail) if len(lam_g) else None
        rows.append(row)
    return pd.DataFrame(rows)


def family_means(suite: pd.DataFrame) -> pd.DataFrame:
    """Per domain, kind and cross-episode family: the mean held-out accuracy over seeds on
    the domain's goal view (wide: one column per family)."""
    parts = []
    for domain in GOAL_SUITE:
        wide = _goal_view(suite, domain).pivot_table(
            index="training", columns="adversary", values="accuracy", aggfunc="mean", sort=False
        )
        parts.append(wide.reset_index().assign(domain=domain))
    return pd.concat(parts, ignore_index=True)


#: the columns of :func:`kinds_vs_baseline`
PAIRED_COLUMNS = ["domain", "kind", "measure", "difference", "lo", "hi", "p", "n_seeds"]
#: what one family of :func:`kinds_vs_baseline`'s tests is (Holm's ``p_holm``)
PAIRED_FAMILY = ["domain"]


def kinds_vs_baseline(outcomes: pd.DataFrame, suite: pd.DataFrame) -> pd.DataFrame:
    """Each kind (controls included) against the baseline of its domain, paired by seed
    (:func:`paired_by_seed`): every cross-episode family's accuracy on the goal view,
    success and exploitability."""
    parts = []
    for domain in DOMAINS:
        part = _goal_view(suite, domain)
        series: dict[str, tuple[pd.DataFrame, str]] = {
            f"accuracy: {fam}": (part[part["adversary"] == fam], "accuracy")
            for fam in part["adversary"].unique()
        }
        out = outcomes[outcomes["domain"] == domain]
        for m in ("static", GOAL_EXPLOIT[domain], "model_gain"):
            if m in out and out[m].notna().any():
                series[m] = (out, m)
        for measure, (frame, value) in series.items():
            paired = paired_by_seed(frame, value, by="training", baseline=BASELINE)
            if paired.empty:
                continue
            paired = paired.rename(columns={"training": "kind", "n_pairs": "n_seeds"})
            parts.append(paired.assign(domain=domain, measure=measure)[PAIRED_COLUMNS])
    if not parts:
        return pd.DataFrame()
    table = pd.concat(parts, ignore_index=True)
    return table.assign(p_holm=holm_by(table, "p", PAIRED_FAMILY))


def analyze(data: dict[str, pd.DataFrame]) -> dict[str, Any]:
    """Outcomes per agent, the strongest opponents, the goal table and λ at the end."""
    outcomes = opponents.per_seed_outcomes(data["episodes"])
    best = strongest(data["suite"])
    cross = data["suite"][data["suite"]["adversary"] != WITHIN_EPISODE]
    return {
        "outcomes": outcomes,
        "strongest": best,
        "goal": goal_table(outcomes, best),
        "lam": final_lam(data["train"]),
        "paired": kinds_vs_baseline(outcomes, cross),
        "families": family_means(cross),
        "curves": opponents.curve_summary(data["curves"]) if len(data["curves"]) else None,
        "noise": data["noise"],
        "train": data["train"],
    }
