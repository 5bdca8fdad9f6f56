"""The memory study's figures: task success against the strongest opponent's accuracy
per agent kind, and the adaptive runs' λ over training."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import pandas as pd

from sadrl.report import pyplot

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["kinds_figure", "lam_paths_figure"]


def kinds_figure(points: pd.DataFrame, panels: Sequence[tuple[str, str]]) -> Figure:
    """Task success against the strongest opponent's accuracy, one panel per domain,
    one colour per agent kind (noise-matched controls hollow).

    ``points`` has one row per (domain, kind, seed) with ``domain``, ``kind``,
    ``accuracy`` and ``success`` (small dots); the per-kind means over seeds are drawn
    large. ``panels`` is (domain, title) of each panel.
    """
    plt = pyplot()
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.2), squeeze=False)
    cmap = plt.get_cmap("tab10")
    for ax, (domain, title) in zip(axes.flat, panels, strict=True):
        p = points[points["domain"] == domain]
        agents = [k for k in dict.fromkeys(p["kind"]) if not k.startswith("noise ≈")]
        for i, kind in enumerate(agents):
            colour = cmap(i % 10)
            for name, hollow in ((kind, False), (f"noise ≈ {kind}", True)):
                q = p[p["kind"] == name]
                if q.empty:
                    continue
                face = "none" if hollow else colour
                ax.scatter(
                    q["accuracy"], q["success"], s=12, alpha=0.5, facecolors=face, edgecolors=colour
                )
                ax.scatter(
                    q["accuracy"].mean(),
                    q["success"].mean(),
                    s=80,
                    marker="s" if hollow else "o",
                    facecolors=face,
                    edgecolors="k" if not hollow else colour,
                    linewidths=1.5,
                    label=name if not hollow else None,
                )
        ax.set(
            xlabel="strongest opponent's accuracy", ylabel="success (paper's opponent)", title=title
        )
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    return fig


def lam_paths_figure(
    train: pd.DataFrame, panels: Sequence[tuple[str, str]], window: int = 50
) -> Figure:
    """λ in use over training for the adaptive runs (rolling mean, one line per seed),
    one panel per domain, one colour per kind; ``train`` has ``domain``, ``kind``,
    ``seed``, ``episode`` and ``lam_used``."""
    plt = pyplot()
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 3.8), squeeze=False)
    cmap = plt.get_cmap("tab10")
    for ax, (domain, title) in zip(axes.flat, panels, strict=True):
        p = train[train["domain"] == domain]
        for i, kind in enumerate(dict.fromkeys(p["kind"])):
            for j, (_, g) in enumerate(p[p["kind"] == kind].groupby("seed")):
                g = g.sort_values("episode")
                rolled = g["lam_used"].rolling(window, min_periods=1).mean()
                ax.plot(
                    g["episode"],
                    rolled,
                    color=cmap(i % 10),
                    lw=1,
                    alpha=0.8,
                    label=kind if j == 0 else None,
                )
        ax.set(xlabel="training episode", ylabel=f"λ in use (rolling {window})", title=title)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig
