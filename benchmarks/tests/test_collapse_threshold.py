"""benchmarks.collapse_threshold: equation 1's break-even deception, by hand."""

from __future__ import annotations

import pandas as pd
import pytest

from benchmarks.collapse_threshold import break_even, threshold_table
from sadrl.deception import paper_reward


@pytest.mark.parametrize("lam", [0.6, 0.8, 0.9, 1.0])
def test_break_even_is_where_a_goal_episode_pays_zero(lam):
    d = break_even(lam)
    assert paper_reward(1.0, 1.0 - d, lam, 100, 10) == pytest.approx(0.0, abs=1e-12)
    assert paper_reward(1.0, 1.0 - (d + 0.01), lam, 100, 10) > 0  # more deceptive: pays
    assert paper_reward(1.0, 1.0 - (d - 0.01), lam, 100, 10) < 0


def test_threshold_table_per_run():
    rows = []
    for seed, (dec, late_success) in enumerate([(0.5, True), (0.3, False)]):
        for ep in range(100):
            early = ep < 50
            rows.append(
                {
                    "run_id": f"r{seed}",
                    "lam": 0.8,
                    "seed": seed,
                    "episode": ep,
                    "success": early or late_success,
                    "deception": dec if early else 0.1,
                }
            )
    table = threshold_table(pd.DataFrame(rows), (0, 50)).set_index("seed")
    assert table.loc[0, "goal_deception"] == pytest.approx(0.5)
    assert bool(table.loc[0, "above_break_even"]) and not bool(table.loc[0, "collapsed"])
    assert not bool(table.loc[1, "above_break_even"]) and bool(table.loc[1, "collapsed"])
