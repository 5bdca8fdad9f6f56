"""The opponents study's figures: each takes its table and returns a Figure."""

from __future__ import annotations

import pandas as pd
from matplotlib.figure import Figure

from sadrl.experiments.opponents.figures import (
    exploitability_figure,
    goal_curve_figure,
    horizon_figure,
    suite_figure,
)


def _ci(value: float) -> dict[str, float]:
    return {"ci_low": value - 0.1, "ci_high": value + 0.1}


def test_suite_figure_has_one_bar_group_per_lambda_and_skips_absent_adversaries():
    summary = pd.DataFrame(
        [
            {"domain": "agw", "training": "static", "view": "goal-blind", "policy": "greedy"}
            | {"lam": lam, "adversary": adv, "accuracy": 0.6}
            | _ci(0.6)
            for lam in (0.0, 0.8)
            for adv in ("tree-3", "knn")
        ]
    )
    fig = suite_figure(summary, "agw", "goal-blind", "greedy", ["tree-3", "mlp", "knn"], "AGW")
    assert isinstance(fig, Figure) and len(fig.axes) == 1
    assert len(fig.axes[0].containers) >= 2  # a bar container per λ
    assert [t.get_text() for t in fig.axes[0].get_xticklabels()] == ["tree-3", "knn"]


def test_exploitability_figure_has_a_panel_per_measure_present():
    success = pd.DataFrame(
        [
            {"domain": domain, "measure": measure, "training": training, "lam": lam}
            | {"value": 0.1}
            | _ci(0.1)
            for domain, measure in (("agw", "exploitability"), ("sam", "exploitability"))
            for training in ("static", "learning")
            for lam in (0.0, 0.5)
        ]
    )
    assert len(exploitability_figure(success).axes) == 2
    calibrated = success[success["domain"] == "sam"].assign(measure="exploitability@calibrated")
    fig = exploitability_figure(pd.concat([success, calibrated], ignore_index=True))
    assert [ax.get_title() for ax in fig.axes][1:] == [
        "SaM, learning shark, default speed",
        "SaM, learning shark, calibrated speed",
    ]


def test_goal_curve_figure_draws_a_line_per_lambda_and_chance():
    curves = pd.DataFrame(
        [
            {"training": "static", "lam": lam, "fraction": f, "accuracy": f, "chance": 0.25}
            for lam in (0.0, 0.8)
            for f in (0.0, 0.5, 1.0)
        ]
    )
    (ax,) = goal_curve_figure(curves).axes
    assert len(ax.get_lines()) == 3


def test_horizon_figure_puts_the_horizons_on_the_axis():
    success = pd.DataFrame(
        [
            {"domain": "sam", "training": "static", "measure": f"model gain@h{h}", "lam": lam}
            | {"value": 0.05}
            | _ci(0.05)
            for h in (5, 10, 20)
            for lam in (0.0, 0.5)
        ]
    )
    (ax,) = horizon_figure(success).axes
    assert [t.get_text() for t in ax.get_xticklabels()] == ["5", "10", "20"]
