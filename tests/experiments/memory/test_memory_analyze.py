"""The memory study's analysis: the strongest opponent, the goal's tests on fixtures,
λ at the end of training and the paired differences from the baseline."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from sadrl.analysis.stats import paired_difference
from sadrl.experiments import memory
from sadrl.experiments.memory import (
    BASELINE,
    control_label,
    final_lam,
    goal_table,
    kinds_vs_baseline,
    strongest,
)


def _suite_rows(domain, training, seed, accs, view="goal-blind", policy="greedy"):
    rows = [
        {
            "domain": domain,
            "training": training,
            "seed": seed,
            "view": view,
            "policy": policy,
            "adversary": fam,
            "accuracy": a,
        }
        for fam, a in accs.items()
    ]
    rows.append({**rows[0], "adversary": "per-episode surrogate", "accuracy": 0.99})
    rows.append({**rows[0], "policy": "deterministic", "adversary": "tree-3", "accuracy": 0.98})
    return rows


def test_strongest_is_the_best_cross_episode_family_on_the_goal_view():
    suite = pd.DataFrame(
        _suite_rows("agw", "baseline", 0, {"tree-3": 0.6, "sequence": 0.8, "knn": 0.7})
        + _suite_rows("sam", "baseline", 0, {"tree-3": 0.5, "forest": 0.4}, "full", "sampled")
    )
    best = strongest(suite).set_index("domain")
    assert best.loc["agw", "accuracy"] == 0.8 and best.loc["agw", "family"] == "sequence"
    # the per-episode surrogate (0.99) and other policies (0.98) are not the goal's
    assert best.loc["sam", "accuracy"] == 0.5


def _fixture(agent_acc, control_acc, agent_success, agent_exploit, seeds=(0, 1, 2, 3, 4)):
    rng = np.random.default_rng(0)
    outcomes, suite = [], []
    for seed in seeds:
        j = rng.normal(0, 0.01, 4)
        cases = {
            BASELINE: (0.80 + j[0], 0.90, 0.30),
            "sad": (agent_acc + j[1], agent_success + j[2], agent_exploit + j[3]),
            control_label("sad"): (control_acc + j[1] / 2, 0.88, np.nan),
        }
        for training, (acc, succ, exploit) in cases.items():
            outcomes.append(
                {
                    "domain": "agw",
                    "training": training,
                    "seed": seed,
                    "static": succ,
                    "exploitability@strong": exploit,
                }
            )
            suite += _suite_rows("agw", training, seed, {"sequence": acc, "tree-3": acc - 0.1})
    return pd.DataFrame(outcomes), pd.DataFrame(suite)


def test_goal_is_reached_by_an_opaque_effective_robust_agent():
    outcomes, suite = _fixture(0.55, 0.79, 0.88, 0.10)
    row = goal_table(outcomes, strongest(suite)).iloc[0]
    assert row["cut"] == pytest.approx(0.25, abs=0.02)
    assert row["keeps task passed"] and row["cut passed"] and row["beyond noise passed"]
    assert row["less exploitable passed"] and row["reached"]


@pytest.mark.parametrize(
    ("args", "fails"),
    [
        ((0.55, 0.55, 0.88, 0.10), "beyond noise"),  # the noise-matched baseline is as opaque
        ((0.55, 0.79, 0.70, 0.10), "keeps task"),  # 0.70 < 0.9 x 0.90
        ((0.70, 0.79, 0.88, 0.10), "cut"),  # a cut of 0.10 < 0.15
        ((0.55, 0.79, 0.88, 0.30), "less exploitable"),  # as exploitable as the baseline
    ],
)
def test_goal_fails_on_the_test_that_fails(args, fails):
    outcomes, suite = _fixture(*args)
    row = goal_table(outcomes, strongest(suite)).iloc[0]
    assert not row[f"{fails} passed"] and not row["reached"]
    others = [c for c in memory.CRITERIA if c != fails]
    assert all(row[f"{c} passed"] for c in others)


def test_kinds_vs_baseline_pairs_every_measure_by_seed():
    outcomes, suite = _fixture(0.55, 0.79, 0.88, 0.10)
    paired = kinds_vs_baseline(outcomes, suite[suite["adversary"] != "per-episode surrogate"])
    assert list(paired.columns) == [
        "domain",
        "kind",
        "measure",
        "difference",
        "lo",
        "hi",
        "p",
        "n_seeds",
        "p_holm",
    ]
    tested = paired["p"].notna()
    assert paired["p_holm"][tested].ge(paired["p"][tested]).all()  # Holm never lowers a p
    assert set(paired["kind"]) == {"sad", control_label("sad")}
    row = paired[(paired["kind"] == "sad") & (paired["measure"] == "static")].iloc[0]
    by_seed = outcomes.pivot_table(index="seed", columns="training", values="static")
    d = paired_difference(by_seed["sad"], by_seed[BASELINE])
    got = (row["difference"], row["lo"], row["hi"])
    assert got == pytest.approx((d["difference"], d["lo"], d["hi"]))
    assert row["p"] == pytest.approx(d["p_paired"]) and row["n_seeds"] == 5
    # the control has no exploitability: no row for it
    exploit = paired[paired["measure"] == "exploitability@strong"]
    assert exploit["kind"].tolist() == ["sad"]


def test_final_lam_is_the_mean_over_the_final_tenth_of_each_run():
    train = pd.DataFrame(
        {
            "episode": list(range(40)) * 2,
            "lam_used": [0.0] * 36 + [0.5] * 4 + [1.0] * 40,
            "surrogate_accuracy": [0.9] * 36 + [0.6] * 4 + [0.7] * 40,
            "domain": "agw",
            "training": "adaptive",
            "seed": [0] * 40 + [1] * 40,
        }
    )
    lam = final_lam(train).set_index("seed")
    assert lam.loc[0, "lam_final"] == 0.5 and lam.loc[0, "train_accuracy"] == pytest.approx(0.6)
    assert lam["tail_episodes"].tolist() == [4, 4]
