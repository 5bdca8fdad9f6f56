"""What the collapse study's data say: the explanations follow the collapse table."""

from __future__ import annotations

import numpy as np
import pandas as pd

from sadrl.experiments import collapse as av


def test_explanations_follow_the_collapse_table():
    collapse = pd.DataFrame(
        {
            "variant": ["paper", "task-timed", "ppo", "budget-2x"],
            "collapses": [True, False, False, True],
            "diff_lo": [np.nan, 0.3, -0.2, -0.1],
        }
    )
    text = av.explanations(collapse)
    assert "bootstraps through it* — supported: task-timed fixes" in text
    # PPO keeps its agents effective but not surely better than paper: not a fix
    assert "cannot find play that is both unpredictable and goal-reaching* — not supported" in text
    assert "too little training* — not supported" in text


def test_an_explanation_is_not_tested_when_its_variants_tests_have_no_power():
    collapse = pd.DataFrame(
        {
            "variant": ["paper", "task-timed", "ppo", "eps-0.2", "budget-2x"],
            "collapses": [True, False, False, False, True],
            "diff_lo": [np.nan, 0.3, 0.2, -0.1, 0.1],
            "untested": ["", "too few seeds", "too few seeds", "", "too few seeds"],
        }
    )
    text = av.explanations(collapse)
    # an interval above 0 on too few seeds is no fix
    assert "bootstraps through it* — not tested (too few seeds): task-timed" in text
    assert "goal-reaching* — not tested (too few seeds): ppo" in text
    # a variant that still collapses fails whatever its test: not supported
    assert "too little training* — not supported" in text
