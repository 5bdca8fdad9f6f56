"""The opponents study's claims: is a SAD agent harder to model, and less exploitable,
than the baseline of the same domain and training, while it still does its task?"""

from __future__ import annotations

import numpy as np
import pandas as pd

from sadrl.experiments.opponents.presets import DOMAINS, LABELS
from sadrl.report import Claim, combine, fmt_ci, fmt_p

__all__ = [
    "CLAIM_EXPLOIT",
    "CLAIM_SUITES",
    "EFFECTIVE",
    "claim_cases",
    "exploit_claim",
    "model_claim",
    "p_text",
    "study_claims",
]

#: An agent "still does its task" when it succeeds in at least this share of episodes
#: against the static opponent: an agent that gave up (AGW at λ >= 0.8) is trivially
#: hard to exploit, and its opacity is not the paper's strategic opacity.
EFFECTIVE = 0.5
#: The suite each domain's "harder to model" claim is judged on: AGW the goal-blind view
#: (what the paper's observer sees); SaM the policy as trained (sampled).
CLAIM_SUITES = {"agw": ("goal-blind", "greedy"), "sam": ("full", "sampled")}
#: The exploitability each domain's claim is judged on: AGW at the observer strength
#: calibrated on the baseline; SaM at the learning shark's speed calibrated on the
#: baseline (static − learning shark there). At the env's default speed SaM's plain
#: ``exploitability`` sits at its ceiling (0.92–0.97 for every kind: the learning shark
#: catches nearly always) and cannot tell agents apart (issue 29, section 2).
CLAIM_EXPLOIT = {"agw": "exploitability@strong", "sam": "exploitability@calibrated"}


def p_text(p: float, untested: str = "") -> str:
    """:func:`sadrl.report.fmt_p`, but ``n/a`` where there is no p (NaN) and no reason:
    this study's reports have always printed ``n/a`` there (the shared helper ``—``);
    ``untested`` (why the test could not be run) where given."""
    if untested:
        return untested
    return "n/a" if np.isnan(p) else fmt_p(p)


def _untested(row: pd.Series) -> str:
    """A comparison row's reason for having no test (``""`` when it has one, or when the
    table predates the column)."""
    why = row.get("untested", "")
    return why if isinstance(why, str) else ""


def claim_cases(comp: pd.DataFrame) -> list[tuple[str, str, float]]:
    """(domain, training, λ) of each claim: the SAD λs that were also trained co-adaptively."""
    cases = []
    for domain in DOMAINS:
        coadaptive = comp[(comp["domain"] == domain) & (comp["training"] == "learning")]
        for lam in sorted(coadaptive["lam"].unique()):
            cases += [(domain, training, float(lam)) for training in ("static", "learning")]
    return cases


def _at(comp: pd.DataFrame, domain: str, training: str, lam: float) -> pd.Series:
    return (comp["domain"] == domain) & (comp["training"] == training) & (comp["lam"] == lam)


def model_claim(
    comp: pd.DataFrame,
    domain: str,
    training: str,
    lam: float,
    view: str,
    policy: str,
    works: float,
) -> Claim:
    """Harder to model: every cross-episode adversary of the suite (``view``,
    ``policy``) less accurate on SAD(λ) than on the baseline, paired p < 0.05, while
    its success ``works`` against the static opponent is at least :data:`EFFECTIVE`."""
    prefix = f"accuracy ({view}, {policy}): "
    at = comp[_at(comp, domain, training, lam) & comp["measure"].str.startswith(prefix)]
    lower = int(((at["difference"] < 0) & (at["p"] < 0.05)).sum())
    higher = int(((at["difference"] > 0) & (at["p"] < 0.05)).sum())
    checks = [(bool(r["difference"] < 0 and r["p"] < 0.05), _untested(r)) for _, r in at.iterrows()]
    supported, untested = combine([*checks, (bool(len(at)) and works >= EFFECTIVE, "")])
    gaps = _untested_count(at)
    return Claim(
        f"{LABELS[domain]}, trained against the {training} opponent: SAD(λ={lam:g}) is "
        f"harder to model than the baseline by every cross-episode adversary ({view} "
        f"view, {policy} actions), while it still does its task (test: lower accuracy, "
        f"paired t by seed p < 0.05, for all {len(at)}; success against the static "
        f"opponent >= {EFFECTIVE}; unit: seed)",
        supported,
        f"lower for {lower} of {len(at)} adversaries, higher for {higher}"
        + (f" ({gaps})" if gaps else "")
        + f"; mean difference {at['difference'].mean():+.3f}; success {works:.2f}",
        untested=untested,
    )


def _untested_count(at: pd.DataFrame) -> str:
    """``2 not tested (too few seeds)``: the rows of ``at`` without a test, by reason."""
    reasons = pd.Series([_untested(r) for _, r in at.iterrows()], dtype=object)
    counts = reasons[reasons != ""].value_counts()
    return "; ".join(f"{n} not tested ({why})" for why, n in counts.items())


def exploit_claim(
    comp: pd.DataFrame, domain: str, training: str, lam: float, works: float
) -> Claim:
    """Less exploitable: the domain's :data:`CLAIM_EXPLOIT` measure (plain
    ``exploitability`` where the domain's was not measured; the claim names the one
    used) lower for SAD(λ) than for the baseline, paired p < 0.05, while ``works`` is
    at least :data:`EFFECTIVE`."""
    measure = CLAIM_EXPLOIT[domain]
    if not ((comp["domain"] == domain) & (comp["measure"] == measure)).any():
        measure = "exploitability"
    row = comp[_at(comp, domain, training, lam) & (comp["measure"] == measure)].iloc[0]
    why = _untested(row)
    supported, untested = combine(
        [(bool(row["difference"] < 0 and row["p"] < 0.05), why), (bool(works >= EFFECTIVE), "")]
    )
    paired = f"paired p: {why}" if why else f"paired p = {p_text(row['p'])}"
    return Claim(
        f"{LABELS[domain]}, trained against the {training} opponent: SAD(λ={lam:g}) is "
        f"less exploitable than the baseline ({measure}), while it still does its "
        f"task (test: lower, paired t by seed p < 0.05; success against the static "
        f"opponent >= {EFFECTIVE}; unit: seed)",
        supported,
        f"difference {fmt_ci(row['difference'], row['lo'], row['hi'])} "
        f"({paired}, Welch p = {p_text(row['p_welch'])}); success {works:.2f}",
        untested=untested,
    )


def study_claims(
    comp: pd.DataFrame, suite: pd.DataFrame, success: pd.Series
) -> tuple[list[Claim], list[Claim]]:
    """The "harder to model" and the "less exploitable" claims of every case of
    :func:`claim_cases`; ``success`` is the mean success against the static opponent
    per (domain, training, λ). SaM's model claim is made on the deterministic actions
    too where the suite has them."""
    model_claims, exploit_claims = [], []
    for domain, training, lam in claim_cases(comp):
        works = float(success.get((domain, training, lam), np.nan))
        view, policy = CLAIM_SUITES[domain]
        if not comp["measure"].str.startswith(f"accuracy ({view}, {policy}): ").any():
            view, policy = suite["view"].iloc[0], suite["policy"].iloc[0]
        model_claims.append(model_claim(comp, domain, training, lam, view, policy, works))
        if domain == "sam" and (suite["policy"] == "deterministic").any():
            model_claims.append(
                model_claim(comp, domain, training, lam, "full", "deterministic", works)
            )
        exploit_claims.append(exploit_claim(comp, domain, training, lam, works))
    return model_claims, exploit_claims
