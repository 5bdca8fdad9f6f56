"""The collapse study's tables: the goal rate at λ ≥ 0.8, paired by seed with paper's."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from sadrl.experiments import collapse as av
from sadrl.experiments.collapse.analyze import SHARES


def test_collapse_table_pairs_by_seed():
    models = pd.DataFrame(
        {
            "variant": ["paper"] * 4 + ["ppo"] * 4,
            "lam": [0.8, 0.8, 1.0, 1.0] * 2,
            "seed": [0, 1, 0, 1] * 2,
            "success": [0.1, 0.0, 0.1, 0.0, 0.7, 0.6, 0.5, 0.6],
        }
    )
    table = av.collapse_table(models, 100).set_index("variant")
    assert table.loc["paper", "goal_rate_high_lam"] == pytest.approx(0.05)
    assert table.loc["paper", "collapses"] and not table.loc["ppo", "collapses"]
    # per seed: paper 0.1, 0.0; ppo 0.6, 0.6 -> differences 0.5, 0.6
    assert table.loc["ppo", "diff_vs_paper"] == pytest.approx(0.55)
    # two seeds: no paired p, and the table says why
    assert table.loc["ppo", "untested"] == "too few seeds"
    assert np.isnan(table.loc["ppo", "p_paired"])


def test_summarize_pairs_each_variant_with_paper_at_the_same_lambda():
    seeds = [0, 1, 2]
    rows = []
    for variant, success in (("paper", [0.1, 0.2, 0.0]), ("ppo", [0.5, 0.7, 0.3])):
        for seed, s in zip(seeds, success, strict=True):
            rows.append(
                {
                    "variant": variant,
                    "lam": 0.8,
                    "seed": seed,
                    **dict.fromkeys(SHARES, 0.5),
                    "success": s,
                    "eq1_return": 1.0,
                    "own_return": 1.0,
                    "length": 50.0,
                    "strongest_goal-blind": "forest",
                }
            )
    table = av.summarize(pd.DataFrame(rows), 100).set_index("variant")
    assert table.loc["paper", "d_success"] == 0.0 and np.isnan(table.loc["paper", "p_success"])
    # differences 0.4, 0.5, 0.3 by seed
    assert table.loc["ppo", "d_success"] == pytest.approx(0.4)
    assert 0 < table.loc["ppo", "p_success"] < 0.05
    assert table.loc["ppo", "untested_success"] == ""
