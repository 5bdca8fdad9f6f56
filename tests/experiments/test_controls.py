"""The §4.3 claims: a test across seeds without power says "not tested", and the
control's difference keeps its interval inside [-1, 1]."""

from __future__ import annotations

import numpy as np
import pandas as pd

from sadrl.experiments.controls import entropy_claims


def _corr(n_seeds: int, untested: str) -> pd.DataFrame:
    nan = np.nan
    base = {"ci_lo": -0.05, "ci_hi": 0.05, "p": 0.5, "p_tost": 0.01, "n": 600, "n_models": 6}
    if untested:
        base |= {"ci_lo": nan, "ci_hi": nan, "p": nan, "p_tost": nan}
    rows = [
        {"scope": "λ=0", "rho": 0.01, "role": "primary", "untested": untested, **base},
        {"scope": "stratified", "rho": 0.0, "role": "primary", "untested": untested, **base},
        {"scope": "pooled", "rho": 0.5, "role": "description", "untested": "", **base},
        {"scope": "partial (λ)", "rho": 0.02, "role": "beside", "untested": "", **base},
    ]
    frame = pd.DataFrame(rows).assign(n_seeds=n_seeds)
    return frame.assign(p_tost_within=frame["p_tost"])


def _control(sad: list[float], control: list[float]) -> pd.DataFrame:
    return pd.DataFrame({"sad_deception": sad, "control_deception": control})


def test_two_seeds_make_every_test_across_seeds_not_tested():
    claims = entropy_claims(
        _corr(2, "too few seeds"), {0.7: _control([0.9, 0.8], [0.1, 0.2])}, episodes=300
    )
    within = next(c for c in claims if c.claim.startswith("within-λ"))
    vanish = next(c for c in claims if c.claim.startswith("controlling for λ"))
    control = next(c for c in claims if "entropy-matched" in c.claim)
    assert within.verdict == vanish.verdict == control.verdict == "not tested (too few seeds)"
    assert "TOST p = too few seeds" in within.evidence


def test_with_enough_seeds_the_claims_are_judged_and_the_interval_stays_in_bounds():
    # a difference near its bound: the t-interval would pass 1, the bounded one does not
    sad, control = [1.0, 0.99, 0.98, 1.0, 0.97], [0.02, 0.0, 0.01, 0.0, 0.03]
    claims = entropy_claims(_corr(5, ""), {0.7: _control(sad, control)}, episodes=300)
    within = next(c for c in claims if c.claim.startswith("within-λ"))
    assert within.verdict == "supported"
    matched = next(c for c in claims if "entropy-matched" in c.claim)
    assert matched.verdict == "supported"
    hi = float(matched.evidence.split("[")[1].split("]")[0].split(", ")[1])
    assert hi <= 1.0
    equal = entropy_claims(_corr(5, ""), {0.7: _control([0.5] * 5, [0.5] * 5)}, episodes=300)
    assert next(c for c in equal if "entropy-matched" in c.claim).verdict == (
        "not tested (no variance)"
    )
