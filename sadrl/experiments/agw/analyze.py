"""The grid world's analysis: episode tables in, summary tables and claims out.

Reads the sweep's episodes (:func:`load`), summarises them per λ with intervals across
seeds and tests the paper's claims (:mod:`.claims`); it runs no policy.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from sadrl.analysis import load_episodes, summarize_by_lam
from sadrl.analysis.stats import CATEGORIES, categorize, final_episodes, per_run_means
from sadrl.experiments.agw.claims import accuracy_claim, gives_up_claim, sweet_spot_claim

__all__ = [
    "EFFECTIVE_GOAL",
    "SAD_LAM",
    "analyze",
    "category_shares",
    "control_lams",
    "effective_lam",
    "load",
]

#: The grid-world control's second SAD agent is the most deceptive λ that still does the
#: task: among the λ > 0 whose mean evaluation goal rate is at least this, the one with
#: the highest mean final-training deception (the deception its surrogate was trained on).
EFFECTIVE_GOAL = 0.5
SAD_LAM = 0.8  # the SAD agent the entropy-matched control is compared with (§4.3)


def load(out: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Training and evaluation episodes of the runs under ``out``, success as 0/1 floats."""
    frames = [load_episodes(out / "runs", phase) for phase in ("train", "eval")]
    return tuple(f.assign(success=f["success"].astype(float)) for f in frames)  # type: ignore[return-value]


def category_shares(frame: pd.DataFrame, threshold: float) -> pd.DataFrame:
    """Share of episodes per λ in each Figure 4 category (rows λ, columns categories)."""
    cats = categorize(frame["success"], frame["deception"], threshold)
    table = pd.crosstab(frame["lam"], cats, normalize="index")
    return table.reindex(columns=list(CATEGORIES), fill_value=0.0)


def _rate_summary(frame: pd.DataFrame) -> pd.DataFrame:
    """:func:`summarize_by_lam` with the goal rate's interval on the logit scale."""
    columns = ["success", "deception", "surrogate_accuracy", "length"]
    return summarize_by_lam(frame, columns, rates=("success",))


def analyze(train: pd.DataFrame, evals: pd.DataFrame) -> dict[str, Any]:
    """Summary table, category shares and the three claims from the episode tables."""
    threshold = float(train["deception"].median())
    final = final_episodes(train)
    shares = category_shares(train, threshold)
    per_run_final = per_run_means(final, ["success", "deception", "surrogate_accuracy"])
    ev_runs = per_run_means(evals, ["surrogate_accuracy", "success", "deception"])
    per_seed_best = [
        float(category_shares(g, threshold)["good and deceptive"].idxmax())
        for _, g in train.groupby("seed")
    ]
    lo, hi = min(train["lam"]), max(train["lam"])
    claims = [
        accuracy_claim(per_run_final, ev_runs),
        sweet_spot_claim(shares, per_seed_best),
        gives_up_claim(per_run_final, lo, hi),
    ]
    return {
        "threshold": threshold,
        "final": _rate_summary(final),
        "eval": _rate_summary(evals),
        "shares": shares,
        "claims": claims,
        "per_run_eval": ev_runs,
        "per_run_final": per_run_final,
    }


def effective_lam(result: dict[str, Any]) -> tuple[float | None, str]:
    """The λ of the second entropy-matched control and the rule that chose it."""
    ev = result["eval"].set_index("lam")
    fin = result["final"].set_index("lam")
    ok = [lam for lam in fin.index if lam > 0 and lam in ev.index]
    ok = [lam for lam in ok if ev.loc[lam, "success"] >= EFFECTIVE_GOAL]
    rule = (
        "The second control's λ is chosen by a rule set in the code (`effective_lam`) "
        "before this run was analysed: among the λ > 0 "
        f"whose mean evaluation goal rate is at least {EFFECTIVE_GOAL}, the one with the "
        "highest mean final-training deception"
    )
    if not ok:
        return None, rule + ": no λ qualifies."
    lam = float(max(ok, key=lambda v: fin.loc[v, "deception"]))
    return lam, (
        rule + f": λ = {lam:g} (goal rate {ev.loc[lam, 'success']:.2f}, final-training "
        f"deception {fin.loc[lam, 'deception']:.3f})."
    )


def control_lams(result: dict[str, Any]) -> tuple[list[float], str]:
    """The SAD λs of the entropy-matched controls — 0.8 and the most deceptive effective
    λ — and the rule that chose the second."""
    lam, choice = effective_lam(result)
    return [SAD_LAM] + ([lam] if lam is not None and lam != SAD_LAM else []), choice
