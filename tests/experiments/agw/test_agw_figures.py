"""The grid world's figures (paper Figures 3-5): each takes the episode table and
returns a Figure with the expected panels."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from sadrl.experiments.agw.figures import category_figure, objective_paths_figure, tradeoff_figure


@pytest.fixture
def episodes() -> pd.DataFrame:
    rng = np.random.default_rng(0)
    rows = []
    for lam in (0.0, 0.8, 1.0):
        for seed in (0, 1):
            for ep in range(120):
                rows.append(
                    {
                        "run_id": f"l{lam}s{seed}",
                        "lam": lam,
                        "seed": seed,
                        "episode": ep,
                        "success": float(rng.random() < 0.9 - 0.6 * lam),
                        "deception": float(np.clip(0.2 + 0.5 * lam + rng.normal(0, 0.1), 0, 1)),
                    }
                )
    return pd.DataFrame(rows)


def test_tradeoff_figure_has_three_panels(episodes):
    fig = tradeoff_figure(episodes, window=20)
    assert isinstance(fig, Figure) and len(fig.axes) == 3
    assert len(fig.axes[0].lines) == 3  # one line per λ


def test_category_figure_stacks_the_four_categories(episodes):
    fig = category_figure(episodes, 0.5)
    assert isinstance(fig, Figure) and len(fig.axes[0].patches) == 4 * 3


def test_paths_figure_one_panel_per_present_lambda(episodes):
    fig = objective_paths_figure(episodes, lams=(0.0, 0.8, 1.0, 0.3), window=30)
    assert len(fig.axes) == 3
