"""The adversaries experiment: exploitability and comparisons on fixtures, and the smoke preset."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pandas as pd
import pytest
from conftest import run_sadrl

from sadrl.envs.grid_world import AdversarialGridWorldEnv
from sadrl.experiments.opponents import (
    EXPLOITING,
    PRESETS,
    analyze,
    choose_strength,
    coadaptive_configs,
    comparisons,
    detours,
    goal_distances,
    per_seed_outcomes,
)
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


def test_claims_fail_when_lambda_changes_nothing():
    result = analyze(
        _episodes(lambda t, lam, o: 0.8 if o == "static" else 0.6), _suite(lambda lam: 0.7)
    )
    assert not any(c.supported for c in result["claims"])


def test_coadaptive_configs_switch_on_the_learning_opponent(tmp_path):
    cfgs = coadaptive_configs("sam", PRESETS["paper"], tmp_path)
    assert sorted({c.lam for c in cfgs}) == [0.0, 0.5]
    assert all(c.env_kwargs == EXPLOITING[c.env] for c in cfgs)
    assert all(c.init_model.startswith(str(tmp_path / "sam" / "base")) for c in cfgs)


def test_reproduce_smoke_reuses_the_domain_runs(tmp_path, agw_smoke, sam_smoke):
    out = tmp_path / "adv"
    shutil.copytree(agw_smoke, out / "agw")
    shutil.copytree(sam_smoke, out / "sam")
    trained = sorted(p.name for p in (out / "agw" / "runs").iterdir())
    result = run_sadrl(
        "reproduce",
        "opponents",
        "--preset",
        "smoke",
        "--out",
        str(out),
        "--no-progress",
        timeout=900,
    )
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in (out / "agw" / "runs").iterdir()) == trained  # not retrained
    report = (out / "report.md").read_text()
    for needle in ("## The adversary suite", "## Exploitability", "Less exploitable?", "sequence"):
        assert needle in report
    for needle in ("## Goal recognition", "goal-blind view", "deterministic actions", "rolls"):
        assert needle in report
    figures = ["suite_agw_goal-blind_greedy.png", "suite_agw_full_greedy.png"]
    figures += ["suite_sam_full_sampled.png", "suite_sam_full_deterministic.png"]
    figures += ["exploitability.png", "goal_recognition.png", "horizons.png"]
    for fig in figures:
        assert (out / "figures" / fig).stat().st_size > 10_000
    suite = pd.read_csv(out / "suite_summary.csv")
    assert {"static", "learning"} == set(suite["training"])
    assert set(suite["adversary"]) >= {"tree-3", "tree-7", "tree-full", "knn", "mlp", "sequence"}
    assert ((suite["accuracy"] >= 0) & (suite["accuracy"] <= 1)).all()
    views = set(zip(suite["domain"], suite["view"], suite["policy"], strict=True))
    assert {("agw", "goal-blind", "greedy"), ("agw", "full", "greedy")} <= views
    assert {("sam", "full", "sampled"), ("sam", "full", "deterministic")} <= views
    exploit = pd.read_csv(out / "exploitability.csv")
    measures = {"static", "learning", "exploitability", "model_gain", "lead"}
    measures |= {"static@strong", "learning@strong", "random@strong", "exploitability@strong"}
    measures |= {"lead@h10", "rollout@h10", "model gain@h10", "model gain@strong"}
    assert measures <= set(exploit["measure"])
    assert set(exploit.loc[exploit["measure"] == "lead", "domain"]) == {"sam"}
    assert set(exploit.loc[exploit["measure"] == "static@strong", "domain"]) == {"agw"}
    calibration = json.loads((out / "calibration.json").read_text())
    assert tuple(calibration["agw"]["level"]) in {(0.15, 1), (1.0, 1)}
    assert calibration["sam"]["level"][0] in {0.7, 1.0}


def test_an_agent_that_gave_up_is_not_counted_as_robust():
    def success(training, lam, opponent):  # SAD agents fail against both opponents alike
        return 0.1 if lam > 0 else (0.9 if opponent == "static" else 0.5)

    result = analyze(_episodes(success), _suite(lambda lam: 0.9 - 0.5 * lam))
    assert not any(c.supported for c in result["claims"])
    assert "success 0.1" in result["claims"][-1].evidence


def test_choose_strength_takes_the_weakest_that_reaches_the_target():
    rows = pd.DataFrame(
        [
            {"level": [p, k], "seed": s, "exploitability": e}
            for (p, k), e in (((0.15, 1), 0.05), ((0.5, 1), 0.3), ((1.0, 1), 0.5))
            for s in range(3)
        ]
    )
    assert choose_strength(rows, "agw") == ((0.5, 1), choose_strength(rows, "agw")[1], True)
    weak = rows.assign(exploitability=rows["exploitability"] / 10)
    level, _, met = choose_strength(weak, "agw")
    assert level == (1.0, 1) and not met  # none reaches it: the largest, said so
    sharks = pd.DataFrame(
        [{"level": [v], "seed": 0, "lead": w} for v, w in ((0.6, 0.9), (0.8, 0.45), (1.0, 0.0))]
    )
    assert choose_strength(sharks, "sam")[0] == (0.8,) and choose_strength(sharks, "sam")[2]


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
