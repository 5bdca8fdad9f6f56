"""Statistics on small fixtures with known answers."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from sadrl.analysis.stats import (
    CATEGORIES,
    RATE_DIFFERENCE,
    bounded_mean_ci,
    categorize,
    mean_ci,
    paired_by_seed,
    rate_ci,
    rolling_mean,
    summarize_by_lam,
)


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


def test_untested_reason_needs_three_seeds_and_some_spread():
    from sadrl.analysis.stats import MIN_SEEDS, untested_reason

    assert MIN_SEEDS == 3
    assert untested_reason([0.8, 0.8]) == "too few seeds"  # make demo's two seeds
    assert untested_reason([0.1, 0.5, np.nan]) == "too few seeds"  # NaN is no seed
    assert untested_reason([0.3, 0.3, 0.3]) == "no variance"
    level = np.array([0.2, 0.4, 0.6])
    assert untested_reason((level + 0.02) - level) == "no variance"  # equal up to rounding
    assert untested_reason([0.1, 0.2, 0.4]) == ""
    assert untested_reason([1.0, 1.0, 1.0], [0.2, 0.3, 0.5]) == ""  # one side spreads
    assert untested_reason([1.0, 1.0, 1.0], [0.2, 0.3]) == "too few seeds"


def test_tests_give_no_p_below_three_seeds_or_without_spread():
    from sadrl.analysis.stats import paired_difference, paired_p, welch_p

    # two seeds: scipy gives numbers, the studies give none
    assert np.isnan(paired_p([0.9, 0.7], [0.5, 0.4]))
    assert np.isnan(welch_p([0.9, 0.7], [0.5, 0.4]))
    assert np.isnan(welch_p([1.0, 1.0, 1.0], [0.0, 0.0, 0.0]))  # no spread: p would be 0
    d = paired_difference(pd.Series([0.9, 0.7]), pd.Series([0.5, 0.4]))
    assert d["untested"] == "too few seeds" and np.isnan(d["p_paired"])
    d = paired_difference(pd.Series([0.9, 0.7, 0.5]), pd.Series([0.8, 0.6, 0.4]))
    assert d["untested"] == "no variance" and np.isnan(d["p_paired"])
    d = paired_difference(pd.Series([0.9, 0.7, 0.6]), pd.Series([0.8, 0.6, 0.4]))
    assert d["untested"] == "" and d["p_paired"] == pytest.approx(
        stats.ttest_rel([0.9, 0.7, 0.6], [0.8, 0.6, 0.4]).pvalue
    )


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
    assert 0.0 < lo < mean < hi < 1.0
    adj = (rates * 300 + 0.5) / 301
    logit = np.log(adj / (1 - adj))
    half = stats.t.ppf(0.975, 1) * logit.std(ddof=1) / np.sqrt(2)
    centre = np.log(0.92 / 0.08)  # the interval lies around the logit of the mean
    assert lo == pytest.approx(1 / (1 + np.exp(-(centre - half))))
    assert hi == pytest.approx(1 / (1 + np.exp(-(centre + half))))
    # all zeros: a degenerate but valid interval that contains the mean
    assert rate_ci([0.0, 0.0, 0.0], n=100)[1] == 0.0
    assert np.isnan(rate_ci([0.5], n=10)[1])


def test_rate_ci_near_one_keeps_the_mean_strictly_inside():
    from sadrl.analysis.stats import rate_ci

    # 29 of 30 episodes on four seeds, 28 on the fifth: the old interval's upper bound
    # was cut to the mean ("0.960 [0.94, 0.960]")
    mean, lo, hi = rate_ci([29 / 30] * 4 + [28 / 30], n=30)
    assert mean == pytest.approx(0.96)
    # by hand: logits of (k + 0.5) / 31 are ln(29.5 / 1.5) (x4) and ln(28.5 / 2.5)
    a, b = np.log(29.5 / 1.5), np.log(28.5 / 2.5)
    m = (4 * a + b) / 5
    sd = np.sqrt((4 * (a - m) ** 2 + (b - m) ** 2) / 4)
    half = 2.7764451 * sd / np.sqrt(5)  # t(0.975, 4)
    centre = np.log(0.96 / 0.04)
    assert lo == pytest.approx(1 / (1 + np.exp(-(centre - half))), rel=1e-6)
    assert hi == pytest.approx(1 / (1 + np.exp(-(centre + half))), rel=1e-6)
    assert lo == pytest.approx(0.9466, abs=1e-4) and hi == pytest.approx(0.9701, abs=1e-4)
    assert lo < mean < hi
    # on the bound only when every rate is on it; the other bound half an episode off
    assert rate_ci([1.0, 1.0, 1.0], n=30) == pytest.approx((1.0, 30.5 / 31, 1.0))
    # interior rates with no spread: no interval at all
    m, lo, hi = rate_ci([29 / 30] * 3, n=30)
    assert m == pytest.approx(29 / 30) and np.isnan(lo) and np.isnan(hi)


def test_summarize_by_lam_keeps_deception_and_accuracy_inside_zero_one():
    # two seeds far apart: "0.35 [-0.14, 0.85]" as a Student t-interval
    frame = pd.DataFrame(
        {
            "run_id": ["a", "b"],
            "lam": [0.8, 0.8],
            "seed": [0, 1],
            "deception": [0.05, 0.65],
            "surrogate_accuracy": [0.95, 0.35],
            "length": [20.0, 60.0],
        }
    )
    assert mean_ci(frame["deception"])[1] < 0
    out = summarize_by_lam(frame, ["deception", "surrogate_accuracy", "length"]).iloc[0]
    for col in ("deception", "surrogate_accuracy"):
        assert 0.0 < out[f"{col}_lo"] < out[col] < out[f"{col}_hi"] < 1.0
    assert out["length_lo"] < 0  # an unbounded measure keeps its t-interval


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


def test_tost_p_matches_two_one_sided_scipy_tests():
    from sadrl.analysis.stats import tost_p

    x = np.array([0.03, -0.05, 0.08, 0.01, -0.02, 0.06, 0.04])
    for margin in (0.05, 0.1, 0.2):
        lower = stats.ttest_1samp(x, -margin, alternative="greater").pvalue
        upper = stats.ttest_1samp(x, margin, alternative="less").pvalue
        assert tost_p(x, margin) == pytest.approx(max(lower, upper))
    assert tost_p(x, 0.2) < 0.001 < 0.5 < tost_p(x, 0.02)  # wide margin: equivalent
    assert tost_p([*x, np.nan], 0.1) == pytest.approx(tost_p(x, 0.1))  # NaN ignored


def test_tost_p_edge_cases():
    from sadrl.analysis.stats import tost_p

    assert np.isnan(tost_p([0.01], 0.1))
    assert np.isnan(tost_p([0.01, np.nan], 0.1))
    assert np.isnan(tost_p([0.01, 0.02], 0.1))  # two seeds: too few
    assert np.isnan(tost_p([0.05, 0.05, 0.05], 0.1))  # sd 0: no variance, no p
    for bad in (0.0, -0.1, float("nan")):
        with pytest.raises(ValueError, match="margin"):
            tost_p([0.0, 0.1], bad)


def _clustered(values_by_cluster: dict[int, list[float]]) -> pd.DataFrame:
    return pd.DataFrame(
        [{"seed": c, "v": v} for c, values in values_by_cluster.items() for v in values]
    )


def _mean_v(frame: pd.DataFrame) -> float:
    return float(frame["v"].mean())


def test_cluster_bootstrap_ci_is_deterministic_given_a_seed():
    from sadrl.analysis.stats import cluster_bootstrap_ci

    rng = np.random.default_rng(4)
    frame = _clustered({c: list(rng.normal(c, 1.0, 5)) for c in range(6)})
    first = cluster_bootstrap_ci(frame, "seed", _mean_v, n_boot=200, seed=7)
    assert cluster_bootstrap_ci(frame, "seed", _mean_v, n_boot=200, seed=7) == first
    assert cluster_bootstrap_ci(frame, "seed", _mean_v, n_boot=200, seed=8) != first
    assert first[0] < frame["v"].mean() < first[1]


def test_cluster_bootstrap_ci_needs_two_clusters_and_a_finite_replicate():
    from sadrl.analysis.stats import cluster_bootstrap_ci

    one = _clustered({0: [0.1, 0.5, 0.9]})
    assert all(np.isnan(cluster_bootstrap_ci(one, "seed", _mean_v, n_boot=50)))
    two = _clustered({0: [0.1], 1: [0.5]})
    nan = cluster_bootstrap_ci(two, "seed", lambda f: float("nan"), n_boot=50)
    assert all(np.isnan(nan))


def test_cluster_bootstrap_ci_resamples_whole_clusters():
    from sadrl.analysis.stats import cluster_bootstrap_ci

    # each cluster a constant block of a different size: every replicate is a weighted
    # mean of the cluster values, so the interval lies within their range
    frame = _clustered({0: [1.0] * 3, 1: [2.0] * 10, 2: [4.0] * 1, 3: [8.0] * 6})
    lo, hi = cluster_bootstrap_ci(frame, "seed", _mean_v, n_boot=300, seed=1)
    assert 1.0 <= lo < hi <= 8.0
    # the statistic sees whole clusters, each as often as it is drawn
    sizes: list[int] = []

    def size_check(f: pd.DataFrame) -> float:
        counts = f["seed"].value_counts()
        block = {0: 3, 1: 10, 2: 1, 3: 6}
        assert all(counts[c] % block[c] == 0 for c in counts.index)
        sizes.append(sum(counts[c] // block[c] for c in counts.index))
        return 0.0

    cluster_bootstrap_ci(frame, "seed", size_check, n_boot=50)
    assert sizes == [4] * 50


def test_paired_difference_pairs_by_index_and_drops_incomplete_pairs():
    from sadrl.analysis.stats import paired_difference

    a = pd.Series([0.92, 0.72, 0.97, 0.62, 0.50], index=[0, 1, 2, 3, 4])
    b = pd.Series([0.85, 0.66, 0.90, 0.57, np.nan], index=[0, 1, 2, 3, 4])
    d = paired_difference(a, b)
    diff = (a - b).dropna()
    assert d["n_pairs"] == 4 and d["difference"] == pytest.approx(diff.mean())
    assert d["p_paired"] == pytest.approx(stats.ttest_rel(a[:4], b[:4]).pvalue)
    assert d["p_welch"] == pytest.approx(stats.ttest_ind(a, b[:4], equal_var=False).pvalue)
    half = stats.t.ppf(0.975, 3) * diff.std(ddof=1) / 2
    assert (d["lo"], d["hi"]) == pytest.approx((diff.mean() - half, diff.mean() + half))


def test_paired_by_seed_hand_computed_and_skips_unpaired_seeds():
    from sadrl.analysis.stats import paired_by_seed

    frame = pd.DataFrame(
        {
            "lam": [0.0, 0.0, 0.0, 0.5, 0.5, 0.5, 0.8],
            "seed": [0, 1, 2, 0, 1, 2, 0],
            "win": [0.5, 0.6, 0.7, 0.6, 0.8, 0.7, 0.9],
        }
    )
    out = paired_by_seed(frame, "win", by="lam", baseline=0.0).set_index("lam")
    assert out.loc[0.5, "difference"] == pytest.approx((0.1 + 0.2 + 0.0) / 3)
    assert out.loc[0.5, "n_pairs"] == 3
    assert out.loc[0.5, "lo"] < out.loc[0.5, "difference"] < out.loc[0.5, "hi"]
    assert out.loc[0.8, "n_pairs"] == 1 and np.isnan(out.loc[0.8, "p"])
    assert paired_by_seed(frame, "win", by="lam", baseline=0.3).empty


def test_final_episodes_is_the_last_tenth_of_each_run():
    from sadrl.analysis.stats import final_episodes

    frame = pd.DataFrame(
        {"run_id": ["a"] * 20 + ["b"] * 10, "episode": list(range(20)) + list(range(10))}
    )
    final = final_episodes(frame)
    assert final.groupby("run_id")["episode"].apply(list).to_dict() == {"a": [18, 19], "b": [9]}


def test_holm_hand_computed_keeps_order_and_skips_nan():
    from sadrl.analysis.stats import holm

    # m = 4 finite p: 0.01·4 = 0.04, 0.02·3 = 0.06, 0.04·2 = 0.08, 0.5·1 = 0.5
    p = [0.04, np.nan, 0.5, 0.01, 0.02]
    adjusted = holm(p)
    np.testing.assert_allclose(adjusted, [0.08, np.nan, 0.5, 0.04, 0.06])
    # running maximum: 0.021·2 = 0.042 is raised to the 0.02·3 = 0.06 before it
    np.testing.assert_allclose(holm([0.02, 0.021, 0.9]), [0.06, 0.06, 0.9])
    assert holm([0.6, 0.7])[0] == 1.0  # capped at 1
    assert np.isnan(holm([np.nan])).all() and holm([]).shape == (0,)


def test_holm_refuses_values_that_are_not_p():
    from sadrl.analysis.stats import holm

    with pytest.raises(ValueError, match="p-values"):
        holm([0.1, 1.5])


def test_bounded_mean_ci_stays_inside_where_the_t_interval_leaves() -> None:
    # the agw case of issue 30: a large negative difference of two rates over 3 seeds
    diffs = [-0.9, -0.95, -0.85]
    _, t_lo, _ = mean_ci(diffs)
    assert t_lo < -1.0  # -0.9 - 4.303 * 0.05 / sqrt(3) = -1.024
    mean, lo, hi = bounded_mean_ci(diffs, -1.0, 1.0, n=100)
    assert mean == pytest.approx(-0.9)
    assert -1.0 < lo < mean < hi < 1.0


def test_bounded_mean_ci_is_rate_ci_on_the_unit_interval_and_t_near_the_middle() -> None:
    rates = [0.2, 0.35, 0.3, 0.25]
    assert bounded_mean_ci(rates, 0.0, 1.0, n=50) == pytest.approx(rate_ci(rates, 50))
    # on [-1, 1] the map is (d + 1) / 2: the same interval, stretched back
    mean, lo, hi = bounded_mean_ci([2 * r - 1 for r in rates], -1.0, 1.0, n=50)
    r_mean, r_lo, r_hi = rate_ci(rates, 50)
    assert (mean, lo, hi) == pytest.approx((2 * r_mean - 1, 2 * r_lo - 1, 2 * r_hi - 1))
    # small differences around 0: the logit scale is nearly linear there
    small = [0.01, -0.02, 0.03, 0.0, -0.01]
    assert bounded_mean_ci(small, -1.0, 1.0, n=10_000) == pytest.approx(mean_ci(small), abs=2e-4)


def test_bounded_mean_ci_refuses_values_outside_or_empty_bounds() -> None:
    with pytest.raises(ValueError, match="outside"):
        bounded_mean_ci([0.5, 1.2], -1.0, 1.0, n=10)
    with pytest.raises(ValueError, match="low < high"):
        bounded_mean_ci([0.5], 1.0, 1.0, n=10)


def test_paired_by_seed_with_bounds_keeps_rate_differences_inside() -> None:
    frame = pd.DataFrame(
        {
            "seed": [0, 1, 2] * 2,
            "lam": [0.0] * 3 + [0.5] * 3,
            "success": [0.95, 1.0, 0.9, 0.05, 0.05, 0.05],
            "episodes": [20] * 6,
        }
    )
    plain = paired_by_seed(frame, "success", by="lam", baseline=0.0).iloc[0]
    bounded = paired_by_seed(frame, "success", by="lam", baseline=0.0, bounds=RATE_DIFFERENCE).iloc[
        0
    ]
    assert plain["lo"] < -1.0
    assert -1.0 < bounded["lo"] < bounded["difference"] < bounded["hi"] < 1.0
    assert bounded["p"] == plain["p"]  # the test is the paired t-test either way
    with pytest.raises(ValueError, match="episodes"):
        paired_by_seed(
            frame.drop(columns="episodes"),
            "success",
            by="lam",
            baseline=0.0,
            bounds=RATE_DIFFERENCE,
        )


def test_holm_by_adjusts_each_family_on_its_own():
    from sadrl.analysis.stats import holm, holm_by

    frame = pd.DataFrame(
        {"family": ["a", "b", "a", "b", "a"], "p": [0.01, 0.02, 0.04, np.nan, 0.03]}
    )
    adjusted = holm_by(frame, "p", ["family"])
    a = frame["family"] == "a"
    assert np.allclose(adjusted[a], holm([0.01, 0.04, 0.03]))  # 0.03, 0.06, 0.06
    assert adjusted[1] == 0.02 and np.isnan(adjusted[3])  # b: one finite test, m = 1
    assert np.allclose(holm_by(frame, "p", []), holm(frame["p"]), equal_nan=True)
