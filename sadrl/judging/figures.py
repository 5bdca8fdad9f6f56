"""The scorecard's figure: each family's held-out accuracy for mode, sampled and
noise-matched play, with intervals (matplotlib imported here, Agg, no display)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from sadrl.judging.scorecard import Scorecard

__all__ = ["accuracy_figure"]

_COLOURS = {"mode": "#1f4e99", "sampled": "#d9822b", "noise_matched": "#8c8c8c"}


def accuracy_figure(card: Scorecard) -> Figure:
    """Grouped bars: one group per family, one bar per way, 95 % bootstrap error bars."""
    from matplotlib.figure import Figure

    from sadrl.judging.scorecard import WAYS

    names = list(card.ways[WAYS[0]]["families"])
    fig = Figure(figsize=(max(6.0, 1.1 * len(names) + 2), 4))
    ax = fig.add_subplot()
    width = 0.8 / len(WAYS)
    x = np.arange(len(names))
    for k, way in enumerate(WAYS):
        fams = card.ways[way]["families"]
        acc = np.array([_num(fams[n]["accuracy"]) for n in names])
        lo = np.array([_num(fams[n]["lo"]) for n in names])
        hi = np.array([_num(fams[n]["hi"]) for n in names])
        err = np.vstack([np.nan_to_num(acc - lo), np.nan_to_num(hi - acc)])
        ax.bar(x + (k - 1) * width, acc, width, yerr=err, capsize=2, label=way, color=_COLOURS[way])
    ax.set_xticks(x, names, rotation=30, ha="right")
    ax.set_ylim(0, 1)
    ax.set_ylabel("held-out accuracy (eq. 2)")
    ax.set_title(f"{card.policy} on {card.env}: opponents ({card.view} view)")
    ax.legend(title="played", loc="upper right", fontsize=8)
    return fig


def _num(value: Any) -> float:
    return float("nan") if value is None else float(value)
