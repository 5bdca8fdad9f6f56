"""The memory study's figures: one panel per domain."""

from __future__ import annotations

import pandas as pd
from matplotlib.figure import Figure

from sadrl.experiments.memory.figures import kinds_figure, lam_paths_figure

PANELS = [("agw", "AGW (goal-blind view)"), ("sam", "SaM (full view)")]


def test_kinds_figure_has_a_panel_per_domain_with_controls_hollow():
    points = pd.DataFrame(
        [
            {"domain": d, "kind": k, "seed": s, "accuracy": 0.5 + 0.1 * s, "success": 0.8}
            for d in ("agw", "sam")
            for k in ("baseline", "λ=0.5", "noise ≈ λ=0.5")
            for s in (0, 1)
        ]
    )
    fig = kinds_figure(points, PANELS)
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels == ["baseline", "λ=0.5"]  # the control shares its kind's colour, unlabelled


def test_lam_paths_figure_draws_a_line_per_seed():
    train = pd.DataFrame(
        [
            {"domain": d, "kind": "adaptive a=0.5", "seed": s, "episode": e, "lam_used": e / 10}
            for d in ("agw", "sam")
            for s in (0, 1)
            for e in range(10)
        ]
    )
    fig = lam_paths_figure(train, PANELS, window=3)
    assert len(fig.axes) == 2 and all(len(ax.lines) == 2 for ax in fig.axes)
