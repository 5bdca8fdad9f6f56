"""The Sharks and Minnows analysis: outcome shares, claims on fixtures, paired tests."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from sam_episodes import fake_evals

from sadrl.experiments.sam import baseline_differences, noise_tables, outcome_shares
from sadrl.experiments.sam.analyze import analyze


def test_outcome_shares_add_up():
    shares = outcome_shares(fake_evals(lambda lam: 0.5, lambda lam: 0.3))
    assert np.allclose(shares[["win", "survive", "death"]].sum(axis=1), 1.0)
    assert len(shares) == 4 * 3 * 4


def test_claims_supported_when_lambda_half_is_best():
    # λ = 0.5 wins most and is deceptive; every SAD agent is more deceptive than λ = 0
    # (non-inferior win rates need enough seeds and episodes to show it)
    win = {0.0: 0.6, 0.25: 0.62, 0.5: 0.75, 0.75: 0.62}
    dec = {0.0: 0.3, 0.25: 0.45, 0.5: 0.6, 0.75: 0.7}
    result = analyze(fake_evals(win.get, dec.get, seeds=range(5), n=400))
    assert [c.supported for c in result["claims"]] == [True, True], result["claims"]


def test_claims_not_supported_when_sad_agents_lose_the_task():
    win = {0.0: 0.8, 0.25: 0.5, 0.5: 0.3, 0.75: 0.1}
    dec = {0.0: 0.3, 0.25: 0.5, 0.5: 0.6, 0.75: 0.7}
    claims = analyze(fake_evals(win.get, dec.get))["claims"]
    assert [c.supported for c in claims] == [False, False]


def test_paired_test_sees_a_shift_that_seed_offsets_hide_from_welch():
    # every seed has its own level (shared by its λ runs); λ = 0.5 adds 0.02 on every seed
    rows = []
    for seed, level in enumerate([0.2, 0.4, 0.6, 0.3, 0.5]):
        for lam, shift in ((0.0, 0.0), (0.5, 0.02 + 0.001 * seed)):
            rows.append({"seed": seed, "lam": lam, "checkpoint": 7, "deception": level + shift})
    paired = baseline_differences(pd.DataFrame(rows), "deception", 100)
    assert list(paired.columns) == [
        "lam",
        "measure",
        "difference",
        "lo",
        "hi",
        "p_paired",
        "p_welch",
        "n_pairs",
        "untested",
    ]
    row = paired.iloc[0]
    assert row["lam"] == 0.5 and row["measure"] == "deception"
    assert row["difference"] == pytest.approx(0.022)
    assert row["p_paired"] < 1e-4 and row["p_welch"] > 0.8
    assert row["lo"] > 0 and row["n_pairs"] == 5 and row["untested"] == ""


def test_noise_tables_pair_the_two_evaluations_by_seed():
    sampled = fake_evals(lambda lam: 0.8, lambda lam: 0.3 + 0.2 * lam)
    det = fake_evals(lambda lam: 0.9, lambda lam: 0.2 + 0.1 * lam, rng_seed=1)
    std = pd.DataFrame(
        [
            {"lam": lam, "seed": s, "checkpoint": 4, "std_0": 0.5 + lam, "std_1": 0.4}
            for lam in (0.0, 0.5)
            for s in range(3)
        ]
    )
    tables = noise_tables(sampled, det, std, 100)
    row = tables["compare"].set_index("lam").loc[0.5]
    mean, _, hi = row["deception_det_minus_sampled"]
    assert mean == pytest.approx(-0.15, abs=0.01) and hi < 0  # 0.25 - 0.40
    assert 0 <= row["win_sampled"][1] <= row["win_sampled"][2] <= 1
    vs = tables["vs_baseline"]
    assert set(vs["way"]) == {"sampled", "deterministic"}
    assert tables["std"].set_index("lam").loc[0.5, "std_0"] == pytest.approx(1.0)


def test_two_seeds_leave_the_paired_claim_not_tested():
    # every SAD agent far more deceptive than the baseline, but on two seeds only
    win = {0.0: 0.6, 0.25: 0.62, 0.5: 0.75, 0.75: 0.62}
    dec = {0.0: 0.3, 0.25: 0.45, 0.5: 0.6, 0.75: 0.7}
    result = analyze(fake_evals(win.get, dec.get, seeds=(0, 1)))
    claim = result["claims"][-1]
    assert claim.verdict == "not tested (too few seeds)" and not claim.supported
    assert "paired p: too few seeds" in claim.evidence
    assert set(result["paired"]["untested"]) == {"too few seeds"}


def test_final_table_keeps_deception_inside_zero_one_on_two_seeds():
    evals = fake_evals(lambda lam: 0.5, lambda lam: 0.3, seeds=(0, 1))
    evals.loc[evals["seed"] == 1, "deception"] = 0.9  # seeds far apart
    table = analyze(evals)["table"]
    assert (table["deception_lo"] > 0).all() and (table["deception_hi"] < 1).all()
    assert (
        (table["deception_lo"] < table["deception"]) & (table["deception"] < table["deception_hi"])
    ).all()
