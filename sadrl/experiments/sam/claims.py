"""The Sharks and Minnows study's two claims (paper §4.2): where λ = 0.5 sits among the
checkpoints, and whether the SAD agents beat the baseline on deception while keeping
the task."""

from __future__ import annotations

import pandas as pd

from sadrl.report import Claim, combine, fmt_ci, p_phrase

__all__ = ["WIN_MARGIN", "paired_claim", "quadrant_claim"]

#: A SAD agent "keeps the task" when its win rate is not more than this below the
#: baseline's (non-inferiority margin of the second claim).
WIN_MARGIN = 0.05


def quadrant_claim(points: pd.DataFrame, med_win: float, med_dec: float) -> Claim | None:
    """λ = 0.5's mean checkpoint against the medians of all checkpoints (descriptive);
    ``None`` when the sweep has no λ = 0.5."""
    quad = points.assign(top_right=(points["win"] > med_win) & (points["deception"] > med_dec))
    share = quad.groupby("lam")["top_right"].mean()
    centre = points.groupby("lam")[["win", "deception"]].mean()
    if 0.5 not in centre.index:
        return None
    c = centre.loc[0.5]
    ok = bool(c["win"] > med_win and c["deception"] > med_dec and share.idxmax() == 0.5)
    return Claim(
        "λ = 0.5 sits in the high-win, high-deception quadrant (descriptive, no test: "
        "its mean point is above both medians and it has the largest share of "
        "checkpoints there; the medians come from the same checkpoints)",
        ok,
        f"λ = 0.5 mean over checkpoints: win {c['win']:.2f}, "
        f"deception {c['deception']:.2f} "
        f"(medians {med_win:.2f}, {med_dec:.2f}); share of checkpoints top-right by λ: "
        + ", ".join(f"{lam:g}: {v:.0%}" for lam, v in share.items()),
    )


def paired_claim(dec: pd.DataFrame, win: pd.DataFrame) -> Claim | None:
    """Deception higher and win rate non-inferior for every λ > 0, from the paired
    differences to the baseline at the final checkpoint; ``None`` without any."""
    if not len(dec):
        return None
    evidence, checks = [], []
    for d, w in zip(dec.itertuples(), win.itertuples(), strict=True):
        checks.append((bool(d.difference > 0 and d.p_paired < 0.05), d.untested))
        checks.append((bool(w.lo > -WIN_MARGIN), w.untested))  # an interval test too
        evidence.append(
            f"λ = {d.lam:g}: deception {fmt_ci(d.difference, d.lo, d.hi, 3)} vs baseline "
            f"({p_phrase('paired p', d.p_paired, d.untested)}; "
            f"{p_phrase('Welch p', d.p_welch)}), win "
            f"{fmt_ci(w.difference, w.lo, w.hi, 3)}"
        )
    supported, untested = combine(checks)
    return Claim(
        "SAD-RL agents beat the baseline on deception without losing task performance "
        "(test, per λ > 0 at the final checkpoint, paired by seed — the λ runs of a "
        "seed continue one base and share evaluation episodes: deception higher with "
        f"paired t p < 0.05, and win rate non-inferior, the 95 % paired interval of "
        f"the win difference above −{WIN_MARGIN}; unit: seed)",
        supported,
        "; ".join(evidence),
        untested=untested,
    )
