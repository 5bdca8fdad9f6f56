"""The opponents study's tables and claims on synthetic agents: exploitability, derived
measures, detours, comparisons paired by seed."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from sadrl.envs.grid_world import AdversarialGridWorldEnv
from sadrl.experiments.opponents import (
    comparisons,
    detours,
    goal_distances,
    per_seed_outcomes,
)
from sadrl.experiments.opponents.analyze import analyze
from sadrl.runtime.evaluation import EVAL_SEED


def _episodes(success_of, lams=(0.0, 0.5), seeds=(0, 1, 2), n=50):
    rng = np.random.default_rng(1)
    rows = []
    for training in ("static", "learning"):
        for lam in lams:
            for seed in seeds:
                for opponent in ("static", "learning"):
                    p = success_of(training, lam, opponent)
                    # seed-to-seed spread (±1 episode), so that paired tests are defined
                    jitter = int(rng.integers(-1, 2))
                    k = min(max(round(p * n) + jitter, 0), n)
                    for i in range(n):
                        rows.append(
                            {
                                "domain": "agw",
                                "training": training,
                                "lam": lam,
                                "seed": seed,
                                "opponent": opponent,
                                "success": i < k,
                                "opponent_fallback": False if opponent == "learning" else None,
                            }
                        )
    return pd.DataFrame(rows)


def _suite(accuracy_of, lams=(0.0, 0.5), seeds=(0, 1, 2)):
    rng = np.random.default_rng(0)
    rows = [
        {
            "domain": "agw",
            "training": training,
            "lam": lam,
            "seed": seed,
            "adversary": adv,
            "accuracy": accuracy_of(lam) + rng.normal(0, 0.01),
        }
        for training in ("static", "learning")
        for lam in lams
        for seed in seeds
        for adv in ("tree-3", "forest", "per-episode surrogate")
    ]
    return pd.DataFrame(rows)


def test_exploitability_is_static_minus_learning_success():
    frame = per_seed_outcomes(_episodes(lambda t, lam, o: 0.9 if o == "static" else 0.6))
    np.testing.assert_allclose(frame["exploitability"], frame["static"] - frame["learning"])
    np.testing.assert_allclose(frame["exploitability"], 0.3, atol=0.05)


def test_claims_hold_when_sad_agents_are_opaque_and_robust():
    def success(training, lam, opponent):
        return 0.9 if opponent == "static" or lam > 0 else 0.5  # the baseline gets exploited

    result = analyze(_episodes(success), _suite(lambda lam: 0.9 - 0.5 * lam))
    assert [c.supported for c in result["claims"]] == [True] * 4


def test_claims_on_two_seeds_are_not_tested():
    def success(training, lam, opponent):
        return 0.9 if opponent == "static" or lam > 0 else 0.5

    seeds = (0, 1)
    result = analyze(
        _episodes(success, seeds=seeds), _suite(lambda lam: 0.9 - 0.5 * lam, seeds=seeds)
    )
    assert [c.verdict for c in result["claims"]] == ["not tested (too few seeds)"] * 4
    assert not any(c.supported for c in result["claims"])
    assert set(result["comparisons"]["untested"]) == {"too few seeds"}
    assert "paired p: too few seeds" in result["claims"][-1].evidence


def test_claims_fail_when_lambda_changes_nothing():
    result = analyze(
        _episodes(lambda t, lam, o: 0.8 if o == "static" else 0.6), _suite(lambda lam: 0.7)
    )
    assert not any(c.supported for c in result["claims"])


def test_an_agent_that_gave_up_is_not_counted_as_robust():
    def success(training, lam, opponent):  # SAD agents fail against both opponents alike
        return 0.1 if lam > 0 else (0.9 if opponent == "static" else 0.5)

    result = analyze(_episodes(success), _suite(lambda lam: 0.9 - 0.5 * lam))
    assert not any(c.supported for c in result["claims"])
    assert "success 0.1" in result["claims"][-1].evidence


def test_detour_is_length_minus_the_goal_distance_on_successes():
    dist = goal_distances(3)
    env = AdversarialGridWorldEnv()
    env.reset(seed=EVAL_SEED + 2)
    assert dist[2] == sum(env.goal) and (dist >= 10).all()
    rows = [
        {
            "domain": "agw",
            "training": "static",
            "lam": 0.0,
            "seed": 0,
            "opponent": "static",
            "episode": k,
            "length": int(dist[k]) + extra,
            "success": ok,
        }
        for k, extra, ok in ((0, 0, True), (1, 4, True), (2, 50, False))
    ]
    table = detours(pd.DataFrame(rows))
    assert table["detour"].iloc[0] == 2.0 and table["successes"].iloc[0] == 2


def test_comparisons_are_paired_by_seed():
    # every seed has its own level; SAD(0.5) is 0.03 below its own seed's baseline
    levels = [0.5, 0.7, 0.9, 0.6, 0.8]
    suite = pd.DataFrame(
        [
            {
                "domain": "agw",
                "training": "static",
                "lam": lam,
                "seed": s,
                "adversary": "tree-3",
                "view": "goal-blind",
                "policy": "greedy",
                "accuracy": lv - (0.03 + 0.001 * s if lam else 0.0),
            }
            for s, lv in enumerate(levels)
            for lam in (0.0, 0.5)
        ]
    )
    outcomes = pd.DataFrame(columns=["domain", "training", "lam", "seed", "exploitability"])
    row = comparisons(outcomes, suite).iloc[0]
    assert row["difference"] == pytest.approx(-0.032)
    assert row["p"] < 1e-4 and row["p_welch"] > 0.5 and row["hi"] < 0


def test_strong_and_horizon_measures_are_differences_per_agent():
    rows = []
    for opponent, p in (
        ("static", 0.9),
        ("learning", 0.8),
        ("static@strong", 0.7),
        ("learning@strong", 0.3),
        ("random@strong", 0.5),
        ("lead@h10", 0.6),
        ("rollout@h10", 0.4),
    ):
        rows += [
            {
                "domain": "x",
                "training": "static",
                "lam": 0.0,
                "seed": 0,
                "opponent": opponent,
                "policy": "sampled",
                "success": i < p * 10,
            }
            for i in range(10)
        ]
    rows += [
        {
            "domain": "x",
            "training": "static",
            "lam": 0.0,
            "seed": 0,
            "opponent": "static",
            "policy": "deterministic",
            "success": False,
        }
        for _ in range(10)
    ]
    out = per_seed_outcomes(pd.DataFrame(rows)).iloc[0]
    assert out["static"] == pytest.approx(0.9)  # the deterministic evaluation is apart
    assert out["exploitability@strong"] == pytest.approx(0.4)
    assert out["model gain@strong"] == pytest.approx(0.2)
    assert out["model gain@h10"] == pytest.approx(0.2)


def test_ci_frame_keeps_a_difference_of_rates_inside_minus_one_one():
    # issue 30's case: a model gain near 1 over few seeds, whose t-interval passes 1
    from sadrl.analysis.stats import mean_ci
    from sadrl.experiments.opponents.analyze import ci_frame

    gains = [0.98, 0.55, 0.95]
    assert mean_ci(gains)[2] > 1.0
    long = pd.DataFrame({"lam": 0.0, "measure": "model gain@strong", "value": gains})
    row = ci_frame(long, ["lam", "measure"], "value", episodes=50).iloc[0]
    assert -1.0 < row["ci_low"] < row["value"] < row["ci_high"] < 1.0
    rates = long.assign(measure="static")
    row = ci_frame(rates, ["lam", "measure"], "value", episodes=50).iloc[0]
    assert 0.0 < row["ci_low"] < row["value"] < row["ci_high"] < 1.0


def _sam_rows(rates, seed=0, n=20):
    return [
        {
            "domain": "sam",
            "training": "static",
            "lam": 0.0,
            "seed": seed,
            "opponent": opponent,
            "policy": "sampled",
            "success": i < p * n,
        }
        for opponent, p in rates.items()
        for i in range(n)
    ]


def test_sam_exploitability_at_the_calibrated_speed_is_static_minus_learning_there():
    rates = {"static": 0.95, "learning": 0.0, "static@learn": 0.9, "learning@learn": 0.45}
    out = per_seed_outcomes(pd.DataFrame(_sam_rows(rates))).iloc[0]
    assert out["exploitability"] == pytest.approx(0.95)  # at its ceiling: kept, not claimed
    assert out["exploitability@calibrated"] == pytest.approx(0.45)
    # an agent evaluated before the calibrated plays: NaN, not a number made up
    old = per_seed_outcomes(pd.DataFrame(_sam_rows({"static": 0.9, "learning": 0.1}))).iloc[0]
    assert np.isnan(old["exploitability@calibrated"])


def test_sam_claim_is_judged_on_the_calibrated_exploitability():
    from sadrl.experiments.opponents import CLAIM_EXPLOIT
    from sadrl.experiments.opponents.claims import exploit_claim

    assert CLAIM_EXPLOIT["sam"] == "exploitability@calibrated"
    rows = []
    for lam in (0.0, 0.5):
        for seed in (0, 1, 2):
            rates = {"static": 0.95, "learning": 0.02, "static@learn": 0.9}
            # the baseline is exploited at the calibrated speed, SAD(0.5) much less
            rates["learning@learn"] = 0.3 + 0.05 * seed if lam == 0 else 0.8 + 0.1 * (seed % 2)
            rows += [r | {"lam": lam} for r in _sam_rows(rates, seed)]
    episodes = pd.DataFrame(rows)
    episodes = pd.concat([episodes, episodes.assign(training="learning")], ignore_index=True)
    outcomes = per_seed_outcomes(episodes)
    suite = pd.DataFrame(columns=["domain", "training", "lam", "seed", "adversary", "view"])
    comp = comparisons(outcomes, suite.assign(policy=None, accuracy=None))
    assert {"exploitability", "exploitability@calibrated"} <= set(comp["measure"])
    claim = exploit_claim(comp, "sam", "static", 0.5, works=0.95)
    assert "(exploitability@calibrated)" in claim.claim and claim.supported
    # without the calibrated plays the claim falls back to the plain one, and says so
    old = comp[comp["measure"] != "exploitability@calibrated"]
    assert "(exploitability)" in exploit_claim(old, "sam", "static", 0.5, 0.95).claim
