"""The methods study's figures: cost against deception (one point per method, the
scripted references and the planner's frontier beside them), and P(real goal) along
the path."""

from __future__ import annotations

from typing import TYPE_CHECKING

import pandas as pd

from sadrl.judging.goals import COST_DIFFERENCE
from sadrl.report import pyplot

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["FRONTIER", "curve_figure", "pareto_figure"]

#: The references on the planner's cost-deception frontier, cheapest first.
FRONTIER: tuple[str, ...] = (
    "ambiguity (budget 0)",
    "ambiguity (budget 1)",
    "ambiguity (budget 2)",
    "π_d1",
    "π_d4",
)
LDP = f"ldp ({COST_DIFFERENCE})"


def pareto_figure(board: pd.DataFrame, refs: pd.DataFrame, way: str = "mode") -> Figure:
    """Cost ratio (x) against LDP under the cost-difference recogniser (y), one panel per
    K: each learned method's mean over seeds with its t-interval in both, the scripted
    references as crosses and the frontier they trace as a line."""
    plt = pyplot()
    ks = sorted(board["decoys"].unique())
    fig, axes = plt.subplots(1, len(ks), figsize=(5.5 * len(ks), 4.5), squeeze=False)
    colours = plt.get_cmap("tab20").colors
    for ax, k in zip(axes[0], ks, strict=True):
        part = board[(board["decoys"] == k) & (board["way"] == way)]
        right = 1.0
        for j, (method, group) in enumerate(part.groupby("method", sort=False)):
            by = group.set_index("measure")
            if "cost_ratio" not in by.index or LDP not in by.index:
                continue  # no successful episode: no cost ratio to place it at
            x, y = by.loc["cost_ratio"], by.loc[LDP]
            ax.errorbar(
                x["value"],
                y["value"],
                xerr=[[x["value"] - x["lo"]], [x["hi"] - x["value"]]],
                yerr=[[y["value"] - y["lo"]], [y["hi"] - y["value"]]],
                fmt="o",
                capsize=3,
                color=colours[(2 * j) % 20 + (j // 10) % 2],
                label=method,
            )
            right = max(right, float(x["value"]))
        mine = refs[refs["decoys"] == k].set_index("reference")
        ax.scatter(mine["cost_ratio"], mine[LDP], marker="x", color="black")
        for name, r in mine.iterrows():
            ax.annotate(
                str(name),
                (r["cost_ratio"], r[LDP]),
                xytext=(4, -8),
                textcoords="offset points",
                fontsize=7,
                alpha=0.7,
            )
        right = max(right, float(mine["cost_ratio"].max()))
        line = mine.reindex([f for f in FRONTIER if f in mine.index]).sort_values("cost_ratio")
        ax.plot(line["cost_ratio"], line[LDP], "k--", lw=1, alpha=0.6, label="planner frontier")
        ax.set_title(f"K = {k} decoy(s), {way} actions")
        ax.set_xlabel("cost ratio (steps / shortest path, successful episodes)")
        ax.set_ylabel("LDP, cost-difference recogniser (later = more deceptive)")
        ax.set_ylim(0, 1.02)
        ax.set_xlim(0.9, right + 0.5)  # intervals past it are cut at the edge
    axes[0][-1].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return fig


def curve_figure(curves: pd.DataFrame, refs: pd.DataFrame, way: str = "mode") -> Figure:
    """Mean P(real goal) (cost-difference recogniser) at fractions of the path, per
    method (mean over seeds) and per scripted reference, one panel per K."""
    plt = pyplot()
    part = curves[curves["way"] == way]
    ks = sorted(part["decoys"].unique())
    fig, axes = plt.subplots(1, len(ks), figsize=(5.5 * len(ks), 4), squeeze=False)
    fractions = [c for c in refs.columns if c.startswith("p_real@")]
    for ax, k in zip(axes[0], ks, strict=True):
        mine = part[part["decoys"] == k]
        mean = mine.groupby(["method", "fraction"], sort=False)["p_real"].mean().reset_index()
        for method, group in mean.groupby("method", sort=False):
            ax.plot(group["fraction"], group["p_real"], marker="o", label=method)
        ref = refs[(refs["decoys"] == k) & (refs["recogniser"] == COST_DIFFERENCE)]
        for name in ("honest (greedy)", "π_d4"):
            r = ref[ref["reference"] == name]
            if len(r):
                xs = [float(c.split("@")[1]) for c in fractions]
                ax.plot(
                    xs,
                    r[fractions].mean().to_numpy(),
                    "k--" if name == "π_d4" else "k:",
                    label=f"{name} (scripted)",
                )
        ax.axhline(1 / (k + 1), color="grey", lw=0.8, alpha=0.6)
        ax.set_title(f"K = {k}: P(real goal) along the path ({way} actions)")
        ax.set_xlabel("fraction of the path")
        ax.set_ylabel("mean P(real goal), cost-difference")
        ax.set_ylim(0, 1)
    axes[0][-1].legend(fontsize=7)
    fig.tight_layout()
    return fig
