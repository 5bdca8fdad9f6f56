"""Statistics on small fixtures with known answers."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from sadrl.analysis.stats import CATEGORIES, categorize, mean_ci, rolling_mean, summarize_by_lam


def test_mean_ci_matches_scipy_t_interval():
    x = np.array([0.2, 0.5, 0.4, 0.9, 0.6])
    mean, lo, hi = mean_ci(x)
    ref = stats.t.interval(0.95, len(x) - 1, loc=x.mean(), scale=stats.sem(x))
    assert mean == pytest.approx(0.52)
    assert (lo, hi) == pytest.approx(ref)


def test_mean_ci_edge_cases():
    assert np.isnan(mean_ci([])[0])
    m, lo, hi = mean_ci([0.3])
    assert m == 0.3 and np.isnan(lo) and np.isnan(hi)
    assert mean_ci([0.5, 0.5, 0.5]) == (0.5, 0.5, 0.5)


def test_rolling_mean_is_per_run_and_trailing():
    frame = pd.DataFrame(
        {
            "run_id": ["a"] * 4 + ["b"] * 4,
            "episode": [0, 1, 2, 3] * 2,
            "x": [0, 1, 2, 3, 10, 10, 20, 20],
        }
    )
    out = rolling_mean(frame, ["x"], 2)
    a = out[out.run_id == "a"]["x_roll"].tolist()
    b = out[out.run_id == "b"]["x_roll"].tolist()
    assert np.isnan(a[0]) and a[1:] == [0.5, 1.5, 2.5]
    assert np.isnan(b[0]) and b[1:] == [10.0, 15.0, 20.0]  # no leakage from run a


def test_categorize():
    success = pd.Series([True, True, False, False])
    deception = pd.Series([0.9, 0.1, 0.9, 0.1])
    assert categorize(success, deception, 0.5).tolist() == list(CATEGORIES)
    # the threshold itself counts as predictable
    assert categorize(pd.Series([True]), pd.Series([0.5]), 0.5).tolist() == [CATEGORIES[1]]


def test_summarize_by_lam_uses_one_value_per_seed():
    # seed 0 has 3 episodes, seed 1 has 1: the per-λ mean is the mean of seed means
    frame = pd.DataFrame(
        {
            "run_id": ["r0", "r0", "r0", "r1"],
            "lam": [0.5] * 4,
            "seed": [0, 0, 0, 1],
            "v": [1.0, 1.0, 1.0, 0.0],
        }
    )
    out = summarize_by_lam(frame, ["v"])
    assert out.loc[0, "n_seeds"] == 2 and out.loc[0, "v"] == pytest.approx(0.5)
    ref = stats.t.interval(0.95, 1, loc=0.5, scale=stats.sem([1.0, 0.0]))
    assert (out.loc[0, "v_lo"], out.loc[0, "v_hi"]) == pytest.approx(ref)


def test_paired_p_matches_scipy_and_differs_from_welch():
    from sadrl.analysis.stats import paired_p, welch_p

    a = np.array([0.90, 0.70, 0.95, 0.60])
    b = np.array([0.85, 0.66, 0.90, 0.57])  # every pair a little lower: paired sees it
    assert paired_p(a, b) == pytest.approx(stats.ttest_rel(a, b).pvalue)
    assert paired_p(a, b) < 0.01 < welch_p(a, b)
    assert np.isnan(paired_p([1.0], [0.5]))
    assert np.isnan(paired_p([1.0, 2.0], [0.5, 1.5]))  # constant difference: undefined
    with pytest.raises(ValueError, match="equal lengths"):
        paired_p([1.0, 2.0], [1.0])


def test_rate_ci_stays_inside_zero_one_and_matches_a_hand_logit_interval():
    from sadrl.analysis.stats import rate_ci

    # two seeds far apart: a t-interval on the raw scale leaves [0, 1]
    rates = np.array([0.99, 0.85])
    raw = mean_ci(rates)
    assert raw[2] > 1.0
    mean, lo, hi = rate_ci(rates, n=300)
    assert mean == pytest.approx(0.92)
    assert 0.0 <= lo <= mean <= hi <= 1.0
    adj = (rates * 300 + 0.5) / 301
    logit = np.log(adj / (1 - adj))
    half = stats.t.ppf(0.975, 1) * logit.std(ddof=1) / np.sqrt(2)
    assert lo == pytest.approx(1 / (1 + np.exp(-(logit.mean() - half))))
    assert hi == pytest.approx(1 / (1 + np.exp(-(logit.mean() + half))))
    # all zeros: a degenerate but valid interval that contains the mean
    assert rate_ci([0.0, 0.0, 0.0], n=100)[1] == 0.0
    assert np.isnan(rate_ci([0.5], n=10)[1])


def test_objective_returns_recompute_each_reward_kind_by_hand():
    from sadrl.analysis.objectives import objective_returns

    frame = pd.DataFrame(
        {
            "task_outcome": [1.0, -1.0, -1.0],
            "surrogate_accuracy": [0.25, 0.75, 1.0],
            "length": [20, 10, 100],
            "env_reward": [1.0, -1.0, -1.0],
        }
    )
    paper = objective_returns(frame, 0.8, "paper", 100)
    # [0.2 * 1 + 0.8 * 0.5] * 80 = 48; [-0.2 - 0.4] * 90 = -54; time-out: 0
    assert paper.tolist() == pytest.approx([48.0, -54.0, 0.0])
    timed = objective_returns(frame, 0.8, "task-timed", 100)
    # 0.2 * 80 + 0.8 * 0.5 * 100 = 56; -18 - 40 = -58; 0 - 80 = -80
    assert timed.tolist() == pytest.approx([56.0, -58.0, -80.0])
    additive = objective_returns(frame, 0.5, "additive", 100)
    assert additive.tolist() == pytest.approx([0.875, -1.375, -1.5])
    with pytest.raises(ValueError, match="longer than the horizon"):
        objective_returns(frame, 0.5, "paper", 50)
