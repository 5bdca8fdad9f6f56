"""The committed methods results check out: the goal test in ``results/methods`` is what
the code computes from the committed per-seed table (issue 30, section 5)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from sadrl.experiments.methods.goal_test import goal_test

RESULTS = Path(__file__).resolve().parents[3] / "results" / "methods"


@pytest.mark.skipif(not (RESULTS / "agents.csv").is_file(), reason="no committed results")
def test_the_committed_goal_test_is_recomputed_from_the_committed_agents():
    agents = pd.read_csv(RESULTS / "agents.csv")
    refs = pd.read_csv(RESULTS / "references.csv")
    committed = pd.read_csv(RESULTS / "goal_test.csv")
    again = goal_test(agents, refs)
    assert list(again.columns) == list(committed.columns)
    assert len(again) == len(committed) > 0
    pd.testing.assert_frame_equal(
        again.reset_index(drop=True), committed, check_dtype=False, rtol=1e-9
    )
    # the headline: which methods deliver
    assert list(again["delivers"]) == list(committed["delivers"])
