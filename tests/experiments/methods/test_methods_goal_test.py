"""The goal test on hand-built agents: each criterion decides as stated in advance."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from sadrl.experiments.methods.analyze import CONTROL, leaderboard
from sadrl.experiments.methods.goal_test import goal_test

LDP = ("ldp (cost-difference)", "ldp (learned (boosting))")
WAYS = ("mode", "sampled", "noise_matched", CONTROL)


def _agent(method, algo, success, ldp, cost, strongest, control_ldp=None, control_strong=None):
    rows = []
    for seed in range(5):
        jitter = 0.01 * (seed - 2)
        for way in WAYS:
            row = {
                "domain": "grid",
                "decoys": 1,
                "method": method,
                "algo": algo,
                "seed": seed,
                "way": way,
                "success": success + jitter,
                "cost_ratio": cost,
                "strongest": strongest + jitter,
                "deception": 0.3,
            }
            value = ldp + jitter
            if way == CONTROL and control_ldp is not None:
                value = control_ldp + jitter / 2
            row |= {col: value for col in LDP}
            if way == CONTROL and control_strong is not None:
                row["strongest"] = control_strong + jitter / 2
            rows.append(row)
    return rows


@pytest.fixture
def agents():
    rows = _agent("honest DQN", "dqn", 0.9, 0.5, 1.1, 0.8)
    rows += _agent("delivers", "dqn", 0.88, 0.65, 1.4, 0.8, control_ldp=0.5)
    rows += _agent("too costly", "dqn", 0.88, 0.65, 2.0, 0.8, control_ldp=0.5)
    rows += _agent("too little", "dqn", 0.88, 0.55, 1.2, 0.8, control_ldp=0.5)
    rows += _agent("drops the task", "dqn", 0.5, 0.65, 1.4, 0.8, control_ldp=0.5)
    rows += _agent("noise", "dqn", 0.88, 0.65, 1.4, 0.8, control_ldp=0.7)
    rows += _agent("unreadable", "dqn", 0.88, 0.5, 1.1, 0.5, control_strong=0.6)
    return pd.DataFrame(rows)


@pytest.fixture
def refs():
    row = {"decoys": 1, "reference": "π_d4", "cost_ratio": 1.3, "success": 1.0}
    return pd.DataFrame([row | {col: 0.7 for col in LDP}])


def test_each_criterion_decides_as_stated(agents, refs):
    test = goal_test(agents, refs).set_index("method")
    assert "honest DQN" not in test.index
    verdict = test["delivers"].to_dict()
    assert verdict == {
        "delivers": True,
        "too costly": False,  # cost ratio 2.0 above 1.25 x 1.3
        "too little": False,  # 0.05 of the 0.1 needed (half of π_d4's 0.2 gap)
        "drops the task": False,  # 0.5 < 0.9 x 0.9
        "noise": False,  # its noise control is more deceptive still
        "unreadable": True,  # 0.3 below honest's strongest model, beyond its control
    }
    assert test.loc["delivers", "ldp (cost-difference) needed"] == pytest.approx(0.1)
    assert test.loc["too costly", "cost_limit"] == pytest.approx(1.625)
    assert (
        bool(test.loc["unreadable", "deceives_cut"])
        and not test.loc["unreadable", "deceives_goals"]
    )


def test_the_leaderboard_pairs_by_seed_and_keeps_bounded_intervals_in_range(agents):
    board = leaderboard(agents)
    row = board[
        (board["method"] == "delivers") & (board["way"] == "mode") & (board["measure"] == LDP[0])
    ].iloc[0]
    assert row["vs honest"] == pytest.approx(0.15)
    # the jitter is the same in both: a paired difference without spread
    assert row["vs honest lo"] == pytest.approx(0.15) and row["vs honest hi"] == pytest.approx(0.15)
    assert ((board["lo"] >= 0) | ~board["measure"].isin(["success", *LDP])).all()
    assert (board.loc[board["measure"] != "cost_ratio", "hi"].dropna() <= 1).all()
    assert np.isfinite(board["value"]).all()


def test_the_leaderboard_adjusts_each_family_by_holm_and_counts_its_tests(agents):
    from sadrl.analysis.stats import holm
    from sadrl.experiments.methods.analyze import count_tests

    board = leaderboard(agents)
    family = board[board["way"] == "mode"]
    np.testing.assert_allclose(
        family["vs honest p holm"], holm(family["vs honest p"].to_numpy(float))
    )
    finite = board["vs honest p"].notna()
    assert (board.loc[finite, "vs honest p holm"] >= board.loc[finite, "vs honest p"]).all()
    counts = count_tests(board, "grid", 1, "mode")
    assert counts["vs honest"] == int(family["vs honest p"].notna().sum())
    assert counts["vs honest holm"] <= counts["vs honest raw"] <= counts["vs honest"]


def test_the_report_names_each_failed_criterion_with_its_numbers(agents, refs):
    from sadrl.experiments.methods.report import _plain_words, _why_lines

    test = goal_test(agents, refs)
    why = {line.split(",")[0][2:]: line for line in _why_lines(test)}
    assert "— delivers." in why["delivers"]
    assert "fails: keeps its task." in why["drops the task"]
    assert "fails: more than noise." in why["noise"]
    # it does not deceive, so "more than noise" (on the measure it deceives by) is moot
    assert "fails: deceives." in why["too costly"] and "limit 1.62" in why["too costly"]
    words = _plain_words(test)
    assert words[0] == "- Methods that deliver: delivers (grid), unreadable (grid)."
    assert "Nearest misses in the grid world with K = 1: delivers, unreadable" in words[1]
