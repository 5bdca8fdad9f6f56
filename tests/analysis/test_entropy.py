"""Entropy statistics against scipy, and the group-difference case of §4.3."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from sadrl.analysis.entropy import bootstrap_ci, entropy_correlations, partial_spearman, spearman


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
    # within each λ, entropy and deception are independent; both means rise with λ
    rng = np.random.default_rng(2)
    rows = []
    for lam in (0.0, 0.25, 0.5, 0.75):
        for _ in range(400):
            rows.append(
                {
                    "lam": lam,
                    "action_entropy": 2 * lam + rng.normal(0, 0.2),
                    "deception": lam + rng.normal(0, 0.1),
                }
            )
    corr = entropy_correlations(pd.DataFrame(rows), n_boot=200).set_index("scope")
    within = corr.loc[[s for s in corr.index if s.startswith("λ=")], "rho"]
    assert (within.abs() < 0.12).all()
    assert corr.loc["pooled", "rho"] > 0.6 and corr.loc["pooled", "p"] < 1e-10
    partial = corr.loc["partial (λ)"]
    assert abs(partial["rho"]) < 0.06 and partial["ci_lo"] < 0 < partial["ci_hi"]


def test_bootstrap_ci_covers_the_mean():
    x = np.random.default_rng(3).normal(1.0, 1.0, 400)
    lo, hi = bootstrap_ci(lambda idx: float(x[idx].mean()), len(x), n_boot=500)
    assert lo < 1.0 < hi and hi - lo < 0.3
