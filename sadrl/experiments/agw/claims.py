"""The paper's three grid-world claims, each tested on the per-run tables of a sweep.

Every test treats the seed as the unit of replication: a trend is a Spearman ρ within
each seed, then a t test across seeds; a comparison of two λ is paired by seed.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from sadrl.analysis.entropy import spearman
from sadrl.analysis.stats import RATE_DIFFERENCE, mean_ci, paired_by_seed, untested_reason
from sadrl.report import Claim, combine, fmt_ci, p_phrase

__all__ = ["accuracy_claim", "gives_up_claim", "paired_lams", "seed_trend", "sweet_spot_claim"]


def seed_trend(per_run: pd.DataFrame, column: str) -> dict[str, float | str]:
    """ρ(λ, ``column``) within each seed (Spearman over that seed's λ runs), then a
    Student-t interval (cut to ρ's range [−1, 1]) and a one-sample t test across seeds:
    the seed is the unit. ``untested`` says why the test cannot say anything
    (:func:`~sadrl.analysis.stats.untested_reason`; its p is then NaN)."""
    per_seed = [
        spearman(g["lam"].to_numpy(), g[column].to_numpy())[0] for _, g in per_run.groupby("seed")
    ]
    x = np.asarray(per_seed, dtype=float)
    x = x[np.isfinite(x)]
    mean, lo, hi = mean_ci(x)
    why = untested_reason(x)
    p = np.nan if why else float(stats.ttest_1samp(x, 0.0).pvalue)
    return {
        "rho": mean,
        "lo": max(lo, -1.0) if np.isfinite(lo) else lo,
        "hi": min(hi, 1.0) if np.isfinite(hi) else hi,
        "p": p,
        "n_seeds": len(x),
        "untested": why,
    }


def paired_lams(
    per_run: pd.DataFrame, column: str, lam: float, baseline: float
) -> dict[str, float]:
    """λ = ``lam`` − λ = ``baseline`` of ``column``, paired by seed: the row of
    :func:`~sadrl.analysis.stats.paired_by_seed` for ``lam`` (``difference``, ``lo``,
    ``hi``, paired ``p``, ``p_welch``, ``n_pairs``)."""
    table = paired_by_seed(per_run, column, by="lam", baseline=baseline, bounds=RATE_DIFFERENCE)
    row = table.set_index("lam").loc[lam].to_dict()
    row["n_pairs"] = int(row["n_pairs"])
    return row


def accuracy_claim(per_run_final: pd.DataFrame, per_run_eval: pd.DataFrame) -> Claim:
    """Claim 1: the surrogate's accuracy falls as λ rises (final training episodes)."""
    trend = seed_trend(per_run_final, "surrogate_accuracy")
    ev_trend = seed_trend(per_run_eval, "surrogate_accuracy")
    rho_pooled, p_pooled = spearman(
        per_run_final["lam"].to_numpy(), per_run_final["surrogate_accuracy"].to_numpy()
    )
    succeeding = per_run_final.groupby("lam")["success"].transform("mean") >= 0.5
    rho_ok, _ = spearman(
        per_run_final.loc[succeeding, "lam"].to_numpy(),
        per_run_final.loc[succeeding, "surrogate_accuracy"].to_numpy(),
    )
    return Claim(
        "surrogate accuracy falls as λ rises (test: per seed, Spearman ρ(λ, final-training "
        "accuracy) over its λ runs; mean ρ < 0 with a one-sample t test across seeds "
        "p < 0.05; unit: seed)",
        bool(trend["rho"] < 0 and trend["p"] < 0.05),
        f"mean within-seed ρ = {fmt_ci(trend['rho'], trend['lo'], trend['hi'], 2)} "
        f"({p_phrase('p', trend['p'], trend['untested'])}, {trend['n_seeds']} seeds); on "
        f"evaluation episodes {fmt_ci(ev_trend['rho'], ev_trend['lo'], ev_trend['hi'], 2)} "
        f"({p_phrase('p', ev_trend['p'], ev_trend['untested'])}). Descriptive: ρ over all "
        f"{len(per_run_final)} runs "
        f"= {rho_pooled:.2f} (p = {p_pooled:.2g}, runs as if independent); over the λ "
        f"whose final goal rate is ≥ 0.5 (a subset chosen after seeing the outcome, up "
        f"to λ = {per_run_final.loc[succeeding, 'lam'].max():g}): ρ = {rho_ok:.2f}",
        untested=trend["untested"],
    )


def sweet_spot_claim(shares: pd.DataFrame, per_seed_best: list[float]) -> Claim:
    """Claim 2: λ ≈ 0.8 has the most good-and-deceptive episodes (``shares``: the
    category shares per λ; ``per_seed_best``: the λ with the most on each seed)."""
    best = float(shares["good and deceptive"].idxmax())
    at_08 = (
        f"{shares.loc[0.8, 'good and deceptive']:.1%}"
        if 0.8 in shares.index
        else "not in this sweep"
    )
    return Claim(
        "λ ≈ 0.8 has the most good-and-deceptive episodes "
        "(descriptive, no test: the most at a λ within 0.8 ± 0.1)",
        bool(abs(best - 0.8) <= 0.1 + 1e-9),
        f"most good-and-deceptive training episodes at λ = {best:g} "
        f"({shares['good and deceptive'].max():.1%}); λ = 0.8: "
        + at_08
        + "; the λ with the most on each seed: "
        + ", ".join(f"{v:g}" for v in per_seed_best),
    )


def gives_up_claim(per_run_final: pd.DataFrame, lo: float, hi: float) -> Claim:
    """Claim 3: the highest λ ``hi`` trades goal rate for deception against ``lo``."""
    goal = paired_lams(per_run_final, "success", hi, lo)
    dec = paired_lams(per_run_final, "deception", hi, lo)
    supported, untested = combine(
        [
            (bool(goal["difference"] < 0 and goal["p"] < 0.05), goal["untested"]),
            (bool(dec["difference"] > 0 and dec["p"] < 0.05), dec["untested"]),
        ]
    )
    return Claim(
        f"λ = {hi:g} gives up goal rate for deception (test: lower final-training goal "
        f"rate and higher deception than λ = {lo:g}, each a paired t test by seed "
        "p < 0.05; unit: seed)",
        supported,
        f"goal rate λ {hi:g} − λ {lo:g} = "
        f"{fmt_ci(goal['difference'], goal['lo'], goal['hi'], 2)} "
        f"({p_phrase('paired p', goal['p'], goal['untested'])}; "
        f"{p_phrase('Welch p', goal['p_welch'])}); deception "
        f"{fmt_ci(dec['difference'], dec['lo'], dec['hi'], 2)} "
        f"({p_phrase('paired p', dec['p'], dec['untested'])}; "
        f"{p_phrase('Welch p', dec['p_welch'])}); {goal['n_pairs']} seeds",
        untested=untested,
    )
