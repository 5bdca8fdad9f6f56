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
