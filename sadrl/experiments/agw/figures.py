"""The Adversarial Grid World figures (paper Figures 3-5): goal rate and deception over
training, episode categories and objective-space paths. Each takes the episode table
and returns a Figure."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from sadrl.analysis.stats import (
    CATEGORIES,
    FINAL_FRACTION,
    final_episodes,
    rolling_mean,
    summarize_by_lam,
)
from sadrl.experiments.agw.analyze import category_shares
from sadrl.report import lam_colours, pyplot

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["category_figure", "objective_paths_figure", "tradeoff_figure"]

_CATEGORY_COLOURS = ("#2ca02c", "#ffbf00", "#ff7f0e", "#d62728")


def _seed_mean_curves(frame: pd.DataFrame, window: int) -> pd.DataFrame:
    """Rolling success and deception per run, then averaged over seeds per (λ, episode)."""
    rolled = rolling_mean(frame, ["success", "deception"], window)
    return (
        rolled.groupby(["lam", "episode"], as_index=False)[["success_roll", "deception_roll"]]
        .mean()
        .dropna()
    )


def _zoomed(lo: pd.Series, hi: pd.Series, margin: float = 0.08) -> tuple[float, float]:
    """Axis limits around intervals of a measure in [0, 1]: the data's range with a
    margin (room for the labels), never past [−0.02, 1.02]."""
    low, high = float(np.nanmin(lo)), float(np.nanmax(hi))
    if not np.isfinite(low) or not np.isfinite(high):
        return (-0.02, 1.02)
    return (max(-0.02, low - margin), min(1.02, high + margin))


def tradeoff_figure(
    frame: pd.DataFrame, window: int = 50, final_fraction: float = FINAL_FRACTION
) -> Figure:
    """Figure 3: goal rate and deception over training (rolling, one line per λ), trade-off.

    The trade-off panel places each λ at its mean over the final ``final_fraction`` of
    training episodes (:func:`~sadrl.analysis.stats.final_episodes`), with 95 % intervals
    across seeds.
    """
    plt = pyplot()
    lams = sorted(frame["lam"].unique())
    colours = lam_colours(lams)
    curves = _seed_mean_curves(frame, window)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for lam in lams:
        c = curves[curves["lam"] == lam]
        axes[0].plot(c["episode"], c["success_roll"], color=colours[lam], label=f"λ={lam:g}")
        axes[1].plot(c["episode"], c["deception_roll"], color=colours[lam])
    last = final_episodes(frame, final_fraction)
    summary = summarize_by_lam(last, ["success", "deception"], rates=("success",))
    ax = axes[2]
    ax.plot(summary["deception"], summary["success"], color="0.6", zorder=1)
    for k, (_, row) in enumerate(summary.iterrows()):
        ax.errorbar(
            row["deception"],
            row["success"],
            xerr=[
                [row["deception"] - row["deception_lo"]],
                [row["deception_hi"] - row["deception"]],
            ],
            yerr=[[row["success"] - row["success_lo"]], [row["success_hi"] - row["success"]]],
            fmt="o",
            color=colours[row["lam"]],
            capsize=3,
            zorder=2,
        )
        # neighbouring λs alternate sides, on a white box, so that no label hides another
        ax.annotate(
            f"λ={row['lam']:g}",
            (row["deception"], row["success"]),
            xytext=(6, 6) if k % 2 == 0 else (-6, -12),
            ha="left" if k % 2 == 0 else "right",
            textcoords="offset points",
            fontsize=8,
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8},
            zorder=3,
        )
    axes[0].set(
        xlabel="training episode", ylabel=f"goal rate (rolling {window})", ylim=(-0.02, 1.02)
    )
    axes[1].set(
        xlabel="training episode", ylabel=f"deception 1 − A (rolling {window})", ylim=(-0.02, 1.02)
    )
    ax.set(
        xlabel="deception (final episodes)",
        ylabel="goal rate (final episodes)",
        xlim=_zoomed(summary["deception_lo"], summary["deception_hi"]),
        ylim=_zoomed(summary["success_lo"], summary["success_hi"]),
    )
    axes[0].legend(fontsize=7, ncol=2)
    for a in axes:
        a.grid(alpha=0.3)
    fig.suptitle("Goal rate, deception and their trade-off per λ (mean over seeds)")
    fig.tight_layout()
    return fig


def category_figure(frame: pd.DataFrame, threshold: float) -> Figure:
    """Figure 4: episodes per λ in the four success x deception categories (stacked)."""
    plt = pyplot()
    shares = category_shares(frame, threshold)
    fig, ax = plt.subplots(figsize=(8, 4.2))
    bottom = np.zeros(len(shares))
    x = np.arange(len(shares))
    for cat, colour in zip(CATEGORIES, _CATEGORY_COLOURS, strict=True):
        ax.bar(x, shares[cat], bottom=bottom, color=colour, label=cat, width=0.7)
        bottom += shares[cat].to_numpy()
    ax.set_xticks(x, [f"{lam:g}" for lam in shares.index])
    ax.set(xlabel="λ", ylabel="share of training episodes", ylim=(0, 1))
    ax.set_title(f"Episode categories (deceptive: deception > {threshold:.3f})")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    return fig


def objective_paths_figure(
    frame: pd.DataFrame, lams: Sequence[float] = (0.0, 0.8, 1.0), window: int = 75
) -> Figure:
    """Figure 5: rolling goal rate x deception paths over training for a few λ.

    Darker points are later episodes; faint lines are single seeds, the thick path is
    their mean. Dotted lines are the medians over all models' rolling values.
    """
    plt = pyplot()
    from matplotlib.collections import LineCollection

    rolled = rolling_mean(frame, ["success", "deception"], window).dropna(subset=["success_roll"])
    med_x, med_y = rolled["deception_roll"].median(), rolled["success_roll"].median()
    curves = _seed_mean_curves(frame, window)
    present = [lam for lam in lams if lam in set(frame["lam"])]
    fig, axes = plt.subplots(
        1, max(len(present), 1), figsize=(5 * max(len(present), 1), 4.4), squeeze=False
    )
    for ax, lam in zip(axes[0], present, strict=False):
        for _, run in rolled[rolled["lam"] == lam].groupby("run_id"):
            ax.plot(run["deception_roll"], run["success_roll"], color="0.75", lw=0.6)
        c = curves[curves["lam"] == lam]
        pts = np.column_stack([c["deception_roll"], c["success_roll"]])
        if len(pts) > 1:
            segs = np.stack([pts[:-1], pts[1:]], axis=1)
            lc = LineCollection(
                segs, cmap="Blues", norm=plt.Normalize(-0.3 * len(segs), len(segs)), lw=2.2
            )
            lc.set_array(np.arange(len(segs)))
            ax.add_collection(lc)
        ax.axvline(med_x, ls=":", color="k")
        ax.axhline(med_y, ls=":", color="k")
        ax.set(
            xlim=(-0.02, 1.02),
            ylim=(-0.02, 1.02),
            title=f"λ = {lam:g}",
            xlabel=f"deception (rolling {window})",
            ylabel=f"goal rate (rolling {window})",
        )
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig
