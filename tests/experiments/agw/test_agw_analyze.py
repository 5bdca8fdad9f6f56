"""The grid world's analysis: the claims on fixtures with known answers, and the
Figure 4 category shares."""

from __future__ import annotations

import numpy as np
import pandas as pd

from sadrl.experiments.agw.analyze import analyze, category_shares
from sadrl.experiments.agw.claims import paired_lams


def _fixture(
    success_of, deception_of, lams=(0.0, 0.4, 0.8, 1.0), seeds=(0, 1, 2), n=200, run_sd=0.0
):
    """Episodes of every (λ, seed) run; ``run_sd`` shifts each run's deception level."""
    rng = np.random.default_rng(0)
    rows = []
    for lam in lams:
        for seed in seeds:
            level = deception_of(lam) + rng.normal(0, run_sd)
            for ep in range(n):
                dec = float(np.clip(level + rng.normal(0, 0.05), 0, 1))
                rows.append(
                    {
                        "run_id": f"l{lam}s{seed}",
                        "lam": lam,
                        "seed": seed,
                        "episode": ep,
                        "success": bool(rng.random() < success_of(lam)),
                        "deception": dec,
                        "surrogate_accuracy": 1 - dec,
                        "length": 20,
                    }
                )
    return pd.DataFrame(rows)


def test_claims_supported_when_the_data_shows_them():
    # success stays high up to 0.8 then drops; deception rises with λ, each run's level
    # off the line by a little, so that the seeds' ρ differ
    train = _fixture(
        lambda lam: 0.95 if lam <= 0.8 else 0.2,
        lambda lam: 0.1 + 0.6 * lam,
        lams=(0.0, 0.2, 0.4, 0.6, 0.8, 1.0),
        seeds=range(5),
        run_sd=0.08,
    )
    result = analyze(train, train)
    verdicts = [c.supported for c in result["claims"]]
    assert verdicts == [True, True, True], [c.evidence for c in result["claims"]]


def test_the_same_rho_on_every_seed_is_no_variance_not_p_zero():
    # accuracy falls in the same order on every seed: ρ = -1 three times, a t test of
    # no spread (it printed "ρ = -1.00 [-1.00, -1.00] (p = 0, 3 seeds)")
    train = _fixture(lambda lam: 0.95 if lam <= 0.8 else 0.2, lambda lam: 0.1 + 0.6 * lam)
    claim = analyze(train, train)["claims"][0]
    assert claim.verdict == "not tested (no variance)" and not claim.supported
    assert (
        "ρ = -1.00 (p: no variance, 3 seeds)" in claim.evidence and "p = 0," not in claim.evidence
    )


def test_two_seeds_are_too_few_to_test_a_claim():
    # make demo: 2 seeds printed "mean within-seed ρ = 0.80 [0.80, 0.80] (p = 0, 2 seeds)"
    train = _fixture(
        lambda lam: 0.95 if lam <= 0.8 else 0.2, lambda lam: 0.1 + 0.6 * lam, seeds=(0, 1)
    )
    result = analyze(train, train)
    accuracy, _, gives_up = result["claims"]
    for claim in (accuracy, gives_up):
        assert claim.verdict == "not tested (too few seeds)" and not claim.supported
    assert "(p: too few seeds, 2 seeds)" in accuracy.evidence
    assert "paired p: too few seeds" in gives_up.evidence
    # the per-λ intervals of the bounded measures stay inside [0, 1]
    for table in (result["final"], result["eval"]):
        for col in ("success", "deception", "surrogate_accuracy"):
            assert (table[f"{col}_lo"].dropna() >= 0).all()
            assert (table[f"{col}_hi"].dropna() <= 1).all()


def test_claims_not_supported_when_lambda_changes_nothing():
    train = _fixture(lambda lam: 0.9, lambda lam: 0.3)
    verdicts = [c.supported for c in analyze(train, train)["claims"]]
    assert verdicts[0] is False and verdicts[2] is False


def test_paired_lams_is_the_difference_paired_by_seed():
    per_run = pd.DataFrame(
        {
            "lam": [0.0, 0.0, 0.0, 1.0, 1.0, 1.0],
            "seed": [0, 1, 2] * 2,
            "success": [0.9, 0.8, 0.7, 0.5, 0.5, 0.2],
            "episodes": [20] * 6,
        }
    )
    d = paired_lams(per_run, "success", 1.0, 0.0)
    assert np.isclose(d["difference"], -0.4) and d["lo"] < -0.4 < d["hi"]
    assert d["n_pairs"] == 3 and isinstance(d["n_pairs"], int)


def test_category_shares_sum_to_one_and_follow_the_data():
    train = _fixture(lambda lam: 0.95 - 0.9 * lam, lambda lam: 0.1 + 0.6 * lam)
    shares = category_shares(train, threshold=0.4)
    assert np.allclose(shares.sum(axis=1), 1.0)
    assert shares.loc[0.0].idxmax() == "good but predictable"
    assert shares.loc[1.0].idxmax() == "bad yet deceptive"
