"""Figures of the paper, reproduced, and of the studies beyond it: each takes its data
(DataFrames, arrays) and returns a Figure. One module per concern: :mod:`.agw`
(Figures 3-5), :mod:`.sam` (Figures 6-7), :mod:`.variants`, :mod:`.beyond` and
:mod:`.adversaries`.

matplotlib is imported inside the functions (Agg backend), so importing the
package stays light and nothing here ever needs a display.
"""

from __future__ import annotations

from sadrl.analysis.figures.agw import (
    category_figure,
    category_shares,
    objective_paths_figure,
    tradeoff_figure,
)
from sadrl.analysis.figures.collapse import variants_figure
from sadrl.analysis.figures.memory import kinds_figure, lam_paths_figure
from sadrl.analysis.figures.opponents import (
    exploitability_figure,
    goal_curve_figure,
    horizon_figure,
    suite_figure,
)
from sadrl.analysis.figures.sam import covariance_ellipse, plot_trajectory, win_deception_figure

__all__ = [
    "category_figure",
    "category_shares",
    "covariance_ellipse",
    "exploitability_figure",
    "goal_curve_figure",
    "horizon_figure",
    "kinds_figure",
    "lam_paths_figure",
    "objective_paths_figure",
    "plot_trajectory",
    "suite_figure",
    "tradeoff_figure",
    "variants_figure",
    "win_deception_figure",
]
