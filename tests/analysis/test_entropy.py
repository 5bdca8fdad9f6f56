"""Entropy statistics against scipy, and the group- and model-difference cases of §4.3."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from sadrl.analysis.entropy import (
    bootstrap_ci,
    entropy_correlations,
    partial_spearman,
    spearman,
    within_model_correlations,
)

COLUMNS = [
    "scope",
    "statistic",
    "rho",
    "ci_lo",
    "ci_hi",
    "ci_method",
    "boot_lo",
    "boot_hi",
    "p",
    "p_tost",
    "n",
    "n_models",
    "n_seeds",
    "role",
    "untested",
]


def test_spearman_matches_scipy():
    rng = np.random.default_rng(0)
    x = rng.normal(size=200)
    y = x + rng.normal(size=200)
    ref = stats.spearmanr(x, y)
    assert spearman(x, y) == pytest.approx((ref.statistic, ref.pvalue))
    assert np.isnan(spearman(np.ones(5), np.arange(5))[0])


def test_partial_spearman_matches_rank_residuals():
    rng = np.random.default_rng(1)
    z = rng.normal(size=300)
    x = z + rng.normal(size=300)
    y = 0.5 * z + 0.3 * x + rng.normal(size=300)
    rx, ry, rz = (stats.rankdata(v) for v in (x, y, z))
    design = np.column_stack([np.ones_like(rz), rz])
    res_x = rx - design @ np.linalg.lstsq(design, rx, rcond=None)[0]
    res_y = ry - design @ np.linalg.lstsq(design, ry, rcond=None)[0]
    ref = stats.pearsonr(res_x, res_y).statistic
    rho, p = partial_spearman(x, y, z)
    assert rho == pytest.approx(ref, abs=1e-10)
    t = ref * np.sqrt((300 - 3) / (1 - ref**2))
    assert p == pytest.approx(2 * stats.t.sf(abs(t), 297))


def test_pooled_correlation_made_by_group_differences_vanishes_when_controlling_for_lambda():
    # within each λ (one run per seed), entropy and deception are independent; both means
    # rise with λ
    rng = np.random.default_rng(2)
    rows = []
    for lam in (0.0, 0.25, 0.5, 0.75):
        for seed in range(4):
            for _ in range(100):
                rows.append(
                    {
                        "run_id": f"lam{lam}-s{seed}",
                        "lam": lam,
                        "seed": seed,
                        "action_entropy": 2 * lam + rng.normal(0, 0.2),
                        "deception": lam + rng.normal(0, 0.1),
                    }
                )
    corr = entropy_correlations(pd.DataFrame(rows), n_boot=200).set_index("scope")
    within = corr.loc[[s for s in corr.index if s.startswith("λ=")], "rho"]
    assert len(within) == 4 and (within.abs() < 0.12).all()
    assert corr.loc["pooled", "rho"] > 0.6 and corr.loc["pooled", "p"] < 1e-10
    partial = corr.loc["partial (λ)"]
    assert abs(partial["rho"]) < 0.06 and partial["ci_lo"] < 0 < partial["ci_hi"]
    strat = corr.loc["stratified"]
    assert abs(strat["rho"]) < 0.06 and strat["ci_lo"] < 0 < strat["ci_hi"]


def _model_drift_frame(
    within_slope: float, *, seeds: int = 5, episodes: int = 60, rng_seed: int = 5
) -> pd.DataFrame:
    """Seeds x λ x checkpoints; each model adds its own offset to entropy AND deception,
    and inside a model deception = ``within_slope`` * entropy + independent noise."""
    rng = np.random.default_rng(rng_seed)
    parts = []
    for seed in range(seeds):
        for lam in (0.0, 0.5, 1.0):
            for checkpoint in range(3):
                offset = rng.normal(0.0, 1.0)
                noise_entropy = rng.normal(0.0, 0.3, episodes)
                noise_deception = rng.normal(0.0, 0.3, episodes)
                parts.append(
                    pd.DataFrame(
                        {
                            "run_id": f"lam{lam}-s{seed}",
                            "lam": lam,
                            "seed": seed,
                            "checkpoint": checkpoint,
                            "action_entropy": offset + noise_entropy,
                            "deception": offset + within_slope * noise_entropy + noise_deception,
                        }
                    )
                )
    return pd.concat(parts, ignore_index=True)


def test_correlation_made_by_model_differences_is_pooled_only():
    # the pseudo-replication case: between-model offsets alone make the pooled ρ large,
    # and partial on λ does not remove them (the offsets do not follow λ); the
    # within-model statistics see no correlation and show it is within ±0.2
    frame = _model_drift_frame(0.0)
    corr = entropy_correlations(frame, n_boot=200, margin=0.2)
    assert list(corr.columns) == COLUMNS
    corr = corr.set_index("scope")
    assert list(corr.index) == ["λ=0", "λ=0.5", "λ=1", "stratified", "pooled", "partial (λ)"]
    assert corr.loc["pooled", "rho"] > 0.5 and corr.loc["pooled", "ci_lo"] > 0.5
    assert corr.loc["partial (λ)", "rho"] > 0.5
    primary = corr[corr["role"] == "primary"]
    assert list(primary.index) == ["λ=0", "λ=0.5", "λ=1", "stratified"]
    assert (primary["rho"].abs() < 0.1).all()
    assert ((primary["ci_lo"] < 0) & (primary["ci_hi"] > 0)).all()
    assert (primary["p"] > 0.05).all()
    assert (primary["p_tost"] < 0.05).all()
    assert corr.loc["stratified", "p_tost"] < 0.001
    assert primary["ci_method"].eq("Student t across seeds").all()
    assert (primary["boot_lo"] <= 0).all() and (primary["boot_hi"] >= 0).all()
    assert corr.loc["pooled", "ci_method"] == "episode bootstrap (description, not a test)"
    assert corr.loc["pooled", "role"] == "description"
    assert corr.loc["partial (λ)", "role"] == "beside"
    assert np.isnan(corr.loc["pooled", "p_tost"])
    # counts: 5 seeds x 3 λ x 3 checkpoints models of 60 episodes
    assert corr.loc["λ=0", ["n", "n_models", "n_seeds"]].tolist() == [900, 15, 5]
    assert corr.loc["stratified", ["n", "n_models", "n_seeds"]].tolist() == [2700, 45, 5]
    assert corr.loc["pooled", ["n", "n_models", "n_seeds"]].tolist() == [2700, 45, 5]
    # the stratified value is the mean over λ of the per-λ means
    per_lam = primary.loc[["λ=0", "λ=0.5", "λ=1"], "rho"]
    assert corr.loc["stratified", "rho"] == pytest.approx(per_lam.mean())


def test_stratified_point_and_p_recomputed_from_the_model_table():
    frame = _model_drift_frame(0.0, rng_seed=6)
    models = within_model_correlations(frame)
    per_seed = models.groupby(["seed", "lam"])["rho"].mean().groupby("seed").mean()
    corr = entropy_correlations(frame, n_boot=50, margin=0.2).set_index("scope")
    assert corr.loc["stratified", "rho"] == pytest.approx(models["rho"].mean())  # balanced
    assert corr.loc["stratified", "p"] == pytest.approx(stats.ttest_1samp(per_seed, 0).pvalue)
    lam0 = models[models["lam"] == 0.0].groupby("seed")["rho"].mean()
    assert corr.loc["λ=0", "rho"] == pytest.approx(lam0.mean())
    assert corr.loc["λ=0", "p"] == pytest.approx(stats.ttest_1samp(lam0, 0).pvalue)
    lower = stats.ttest_1samp(lam0, -0.2, alternative="greater").pvalue
    upper = stats.ttest_1samp(lam0, 0.2, alternative="less").pvalue
    assert corr.loc["λ=0", "p_tost"] == pytest.approx(max(lower, upper))


def test_a_real_within_model_correlation_is_found():
    corr = entropy_correlations(_model_drift_frame(0.5), n_boot=200).set_index("scope")
    primary = corr[corr["role"] == "primary"]
    assert (primary["rho"] > 0.3).all()
    assert (primary["ci_lo"] > 0).all()
    assert (primary["p"] < 0.001).all()
    assert (primary["p_tost"] > 0.5).all()  # far from equivalent to 0


def test_one_seed_gives_nan_across_seed_tests_not_an_error():
    frame = _model_drift_frame(0.0, seeds=1, episodes=30)
    corr = entropy_correlations(frame, n_boot=50).set_index("scope")
    primary = corr[corr["role"] == "primary"]
    assert primary["rho"].notna().all() and (primary["n_seeds"] == 1).all()
    for col in ("ci_lo", "ci_hi", "p", "p_tost"):
        assert primary[col].isna().all()
    assert corr.loc["partial (λ)", ["ci_lo", "ci_hi"]].isna().all()
    assert corr.loc["pooled", ["ci_lo", "ci_hi"]].notna().all()  # episodes still resample


def test_within_model_correlations_match_scipy_per_model():
    entropy_a = [0.1, 0.4, 0.35, 0.8, 0.6]
    deception_a = [0.2, 0.1, 0.5, 0.7, 0.9]
    entropy_b = [1.0, 0.2, 0.5, 0.3]
    deception_b = [0.3, 0.9, 0.4, 0.6]
    frame = pd.DataFrame(
        {
            "run_id": ["r"] * 9,
            "lam": [0.5] * 9,
            "seed": [3] * 9,
            "checkpoint": [2] * 5 + [1] * 4,
            "action_entropy": entropy_a + entropy_b,
            "deception": deception_a + deception_b,
        }
    )
    out = within_model_correlations(frame)
    assert list(out.columns) == ["run_id", "checkpoint", "lam", "seed", "rho", "p", "n"]
    assert out["checkpoint"].tolist() == [1, 2]  # sorted by model
    ref_b, ref_a = stats.spearmanr(entropy_b, deception_b), stats.spearmanr(entropy_a, deception_a)
    assert out["rho"].tolist() == pytest.approx([ref_b.statistic, ref_a.statistic])
    assert out["p"].tolist() == pytest.approx([ref_b.pvalue, ref_a.pvalue])
    assert out["n"].tolist() == [4, 5]
    assert out["lam"].tolist() == [0.5, 0.5] and out["seed"].tolist() == [3, 3]
    # pooled over both checkpoints the answer would differ: they are separate models
    pooled = stats.spearmanr(entropy_a + entropy_b, deception_a + deception_b).statistic
    assert pooled not in out["rho"].tolist()


def test_within_model_correlations_without_checkpoints_group_by_run():
    frame = pd.DataFrame(
        {
            "run_id": ["a"] * 4 + ["b"] * 3 + ["c"] * 2,
            "lam": [0.0] * 4 + [1.0] * 3 + [1.0] * 2,
            "seed": [0] * 4 + [1] * 3 + [2] * 2,
            "action_entropy": [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.1, 0.2],
            "deception": [0.4, 0.3, 0.2, 0.1, 0.5, 0.5, 0.5, 0.1, 0.3],
        }
    )
    for table in (frame, frame.assign(checkpoint=np.nan)):
        out = within_model_correlations(table)
        assert out["run_id"].tolist() == ["a", "b", "c"]
        assert out["checkpoint"].isna().all()
        assert out.loc[0, "rho"] == pytest.approx(-1.0)
        assert np.isnan(out.loc[1, "rho"])  # constant deception
        assert np.isnan(out.loc[2, "rho"])  # fewer than 3 episodes
        assert out["n"].tolist() == [4, 3, 2]


def test_bootstrap_ci_covers_the_mean():
    x = np.random.default_rng(3).normal(1.0, 1.0, 400)
    lo, hi = bootstrap_ci(lambda idx: float(x[idx].mean()), len(x), n_boot=500)
    assert lo < 1.0 < hi and hi - lo < 0.3


def test_two_seeds_or_no_variance_say_so_instead_of_a_p():
    # make demo's case: two seeds gave "0.80 [0.80, 0.80] (p = 0)"; now no interval, no p
    two = entropy_correlations(_model_drift_frame(0.5, seeds=2), n_boot=20).set_index("scope")
    primary = two[two["role"] == "primary"]
    assert (primary["untested"] == "too few seeds").all()
    for col in ("ci_lo", "ci_hi", "p", "p_tost"):
        assert primary[col].isna().all()
    tested = entropy_correlations(_model_drift_frame(0.5, seeds=3), n_boot=20)
    assert (tested.loc[tested["role"] == "primary", "untested"] == "").all()
    assert tested.loc[tested["role"] == "primary", "p"].notna().all()
