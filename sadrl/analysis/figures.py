"""Figures of the paper, reproduced: each takes a DataFrame and returns a Figure.

matplotlib is imported inside the functions (Agg backend), so importing the
package stays light and nothing here ever needs a display.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from sadrl.analysis.stats import CATEGORIES, categorize, rolling_mean, summarize_by_lam

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "category_figure",
    "kinds_figure",
    "lam_paths_figure",
    "objective_paths_figure",
    "tradeoff_figure",
    "variants_figure",
    "win_deception_figure",
]

_CATEGORY_COLOURS = ("#2ca02c", "#ffbf00", "#ff7f0e", "#d62728")


def _pyplot():
    import matplotlib.pyplot as plt

    return plt


def _lam_colours(lams: Sequence[float]) -> dict[float, tuple]:
    plt = _pyplot()
    cmap = plt.get_cmap("viridis")
    span = max(lams) - min(lams) or 1.0
    return {lam: cmap((lam - min(lams)) / span) for lam in lams}


def _seed_mean_curves(frame: pd.DataFrame, window: int) -> pd.DataFrame:
    """Rolling success and deception per run, then averaged over seeds per (λ, episode)."""
    rolled = rolling_mean(frame, ["success", "deception"], window)
    return (
        rolled.groupby(["lam", "episode"], as_index=False)[["success_roll", "deception_roll"]]
        .mean()
        .dropna()
    )


def tradeoff_figure(frame: pd.DataFrame, window: int = 50, final_fraction: float = 0.1) -> Figure:
    """Figure 3: goal rate and deception over training (rolling, one line per λ), trade-off.

    The trade-off panel places each λ at its mean over the final ``final_fraction`` of
    training episodes, with 95 % intervals across seeds.
    """
    plt = _pyplot()
    lams = sorted(frame["lam"].unique())
    colours = _lam_colours(lams)
    curves = _seed_mean_curves(frame, window)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for lam in lams:
        c = curves[curves["lam"] == lam]
        axes[0].plot(c["episode"], c["success_roll"], color=colours[lam], label=f"λ={lam:g}")
        axes[1].plot(c["episode"], c["deception_roll"], color=colours[lam])
    last = frame[
        frame["episode"]
        >= frame.groupby("run_id")["episode"].transform("max") * (1 - final_fraction)
    ]
    summary = summarize_by_lam(last, ["success", "deception"], rates=("success",))
    ax = axes[2]
    ax.plot(summary["deception"], summary["success"], color="0.6", zorder=1)
    for _, row in summary.iterrows():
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
        ax.annotate(
            f"{row['lam']:g}",
            (row["deception"], row["success"]),
            xytext=(4, 4),
            textcoords="offset points",
            fontsize=8,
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
        xlim=(-0.02, 1.02),
        ylim=(-0.02, 1.02),
    )
    axes[0].legend(fontsize=7, ncol=2)
    for a in axes:
        a.grid(alpha=0.3)
    fig.suptitle("Goal rate, deception and their trade-off per λ (mean over seeds)")
    fig.tight_layout()
    return fig


def category_shares(frame: pd.DataFrame, threshold: float) -> pd.DataFrame:
    """Share of episodes per λ in each Figure 4 category (rows λ, columns categories)."""
    cats = categorize(frame["success"], frame["deception"], threshold)
    table = pd.crosstab(frame["lam"], cats, normalize="index")
    return table.reindex(columns=list(CATEGORIES), fill_value=0.0)


def category_figure(frame: pd.DataFrame, threshold: float) -> Figure:
    """Figure 4: episodes per λ in the four success x deception categories (stacked)."""
    plt = _pyplot()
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
    plt = _pyplot()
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


def covariance_ellipse(points: np.ndarray, n_sigma: float) -> tuple[float, float, float]:
    """Width, height and angle (degrees) of the ``n_sigma`` ellipse of 2-D ``points``."""
    cov = np.cov(points, rowvar=False)
    values, vectors = np.linalg.eigh(cov)
    values = np.clip(values, 0.0, None)
    angle = float(np.degrees(np.arctan2(vectors[1, -1], vectors[0, -1])))
    return 2 * n_sigma * float(np.sqrt(values[-1])), 2 * n_sigma * float(np.sqrt(values[0])), angle


def win_deception_figure(
    points: pd.DataFrame, medians: tuple[float, float] | None = None
) -> Figure:
    """Figure 7: win proportion vs deception for every checkpoint, 1-3σ ellipses per λ.

    ``points`` has one row per (run, checkpoint) with ``lam``, ``win`` and ``deception``.
    """
    plt = _pyplot()
    from matplotlib.patches import Ellipse

    lams = sorted(points["lam"].unique())
    colours = _lam_colours(lams)
    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    for lam in lams:
        p = points[points["lam"] == lam]
        ax.scatter(p["deception"], p["win"], color=colours[lam], s=18, label=f"λ={lam:g}")
        xy = p[["deception", "win"]].to_numpy(float)
        if len(xy) >= 3:
            for k in (1, 2, 3):
                w, h, angle = covariance_ellipse(xy, k)
                ax.add_patch(
                    Ellipse(
                        xy.mean(axis=0),
                        w,
                        h,
                        angle=angle,
                        fill=False,
                        color=colours[lam],
                        alpha=0.8 / k,
                        lw=1.2,
                    )
                )
    if medians is not None:
        ax.axhline(medians[0], ls=":", color="k")
        ax.axvline(medians[1], ls=":", color="k")
    # zoom on the data (both axes are proportions): the checkpoints may sit in a corner
    pad = 0.05
    ax.set_xlim(
        max(-0.02, points["deception"].min() - pad), min(1.02, points["deception"].max() + pad)
    )
    ax.set_ylim(max(-0.02, points["win"].min() - pad), min(1.02, points["win"].max() + pad))
    ax.set(
        xlabel="deception 1 − Ā",
        ylabel="win proportion",
        title="Checkpoints against the equal-speed shark",
    )
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def variants_figure(points: pd.DataFrame, variants: Sequence[str]) -> Figure:
    """Goal rate against deception, one panel per variant, λ as colour.

    ``points`` has one row per model with ``variant``, ``lam``, ``success`` and
    ``deception`` (small dots) ; the per-λ means over models are drawn large.
    """
    plt = _pyplot()
    lams = sorted(points["lam"].unique())
    colours = _lam_colours(lams)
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


def kinds_figure(points: pd.DataFrame, panels: Sequence[tuple[str, str]]) -> Figure:
    """Task success against the strongest opponent's accuracy, one panel per domain,
    one colour per agent kind (noise-matched controls hollow).

    ``points`` has one row per (domain, kind, seed) with ``domain``, ``kind``,
    ``accuracy`` and ``success`` (small dots); the per-kind means over seeds are drawn
    large. ``panels`` is (domain, title) of each panel.
    """
    plt = _pyplot()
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
    plt = _pyplot()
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
