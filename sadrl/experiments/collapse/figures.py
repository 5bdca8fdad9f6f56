"""The grid-world variants figure: goal rate against deception, one panel per variant."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import pandas as pd

from sadrl.report import lam_colours, pyplot

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["variants_figure"]


def variants_figure(points: pd.DataFrame, variants: Sequence[str]) -> Figure:
    """Goal rate against deception, one panel per variant, λ as colour.

    ``points`` has one row per model with ``variant``, ``lam``, ``success`` and
    ``deception`` (small dots) ; the per-λ means over models are drawn large.
    """
    plt = pyplot()
    lams = sorted(points["lam"].unique())
    colours = lam_colours(lams)
    cols = min(4, len(variants))
    rows = -(-len(variants) // cols)
    fig, axes = plt.subplots(
        rows, cols, figsize=(3.2 * cols, 3.0 * rows), sharex=True, sharey=True, squeeze=False
    )
    for ax, name in zip(axes.flat, variants, strict=False):
        p = points[points["variant"] == name]
        for lam in lams:
            q = p[p["lam"] == lam]
            if q.empty:
                continue
            ax.scatter(q["deception"], q["success"], color=colours[lam], s=10, alpha=0.6)
            ax.scatter(
                q["deception"].mean(),
                q["success"].mean(),
                color=colours[lam],
                s=60,
                edgecolor="k",
                label=f"λ={lam:g}",
            )
        ax.set_title(name, fontsize=10)
        ax.grid(alpha=0.3)
        ax.set_xlim(-0.02, 0.82)
        ax.set_ylim(-0.03, 1.03)
    for ax in axes.flat[len(variants) :]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("deception 1 − A (eval)")
    for ax in axes[:, 0]:
        ax.set_ylabel("goal rate (eval)")
    axes.flat[0].legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    return fig
