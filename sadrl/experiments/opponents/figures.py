"""The opponents study's figures: the adversary suite's accuracy, exploitability, goal
recognition and the rollout shark's horizons. Each takes a table of
:func:`~sadrl.experiments.opponents.analyze.analyze` and returns a Figure; matplotlib
is imported inside the functions, so importing the study stays light."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import pandas as pd

__all__ = ["exploitability_figure", "goal_curve_figure", "horizon_figure", "suite_figure"]


def suite_figure(
    summary: pd.DataFrame,
    domain: str,
    view: str,
    policy: str,
    families: Iterable[str],
    label: str,
):
    """Held-out accuracy of each adversary, one bar per λ (agents trained vs the static one).

    ``families`` names the adversaries in plotting order (those absent from ``summary``
    are skipped); ``label`` names the domain in the title.
    """
    from matplotlib.figure import Figure

    data = summary[
        (summary["domain"] == domain)
        & (summary["training"] == "static")
        & (summary["view"] == view)
        & (summary["policy"] == policy)
    ]
    present = set(data["adversary"])
    adversaries = [a for a in families if a in present]
    lams = sorted(data["lam"].unique())
    fig = Figure(figsize=(10, 4))
    ax = fig.add_subplot()
    width = 0.8 / max(len(lams), 1)
    cmap = __import__("matplotlib").colormaps["viridis"]
    for k, lam in enumerate(lams):
        d = data[data["lam"] == lam].set_index("adversary").reindex(adversaries)
        x = np.arange(len(adversaries)) + (k - (len(lams) - 1) / 2) * width
        err = np.vstack([d["accuracy"] - d["ci_low"], d["ci_high"] - d["accuracy"]])
        ax.bar(
            x,
            d["accuracy"],
            width,
            yerr=np.nan_to_num(err),
            color=cmap(k / max(len(lams) - 1, 1)),
            label=f"λ={lam:g}",
            capsize=1.5,
        )
    ax.set_xticks(np.arange(len(adversaries)), adversaries, rotation=25, ha="right")
    ax.set(
        ylabel="held-out accuracy",
        ylim=(0, 1.15),
        title=f"{label} ({view} view, {policy} actions): how well each opponent "
        "model predicts the agent",
    )
    ax.legend(ncol=min(len(lams), 9), fontsize="small", loc="upper center")
    fig.tight_layout()
    return fig


def exploitability_figure(success: pd.DataFrame):
    """Exploitability against λ per domain and measure, static-trained and co-adaptive
    (each legend entry says what the agents were trained against; the intervals of a
    difference of rates stay inside [−1, 1], so the axis stops at 1)."""
    from matplotlib.figure import Figure

    panels = [
        ("agw", "exploitability", "AGW, paper's observer"),
        ("agw", "exploitability@strong", "AGW, calibrated observer"),
        ("sam", "exploitability", "SaM, learning shark, default speed"),
        ("sam", "exploitability@calibrated", "SaM, learning shark, calibrated speed"),
    ]
    panels = [
        p for p in panels if ((success["domain"] == p[0]) & (success["measure"] == p[1])).any()
    ]
    fig = Figure(figsize=(4.5 * max(len(panels), 1), 3.8))
    for k, (domain, measure, title) in enumerate(panels):
        ax = fig.add_subplot(1, len(panels), k + 1)
        for training, marker, shift in (("static", "o", -0.01), ("learning", "s", 0.01)):
            d = success[
                (success["domain"] == domain)
                & (success["training"] == training)
                & (success["measure"] == measure)
            ]
            if d.empty:
                continue
            err = np.vstack([d["value"] - d["ci_low"], d["ci_high"] - d["value"]])
            label = (
                "trained against the static opponent"
                if training == "static"
                else "trained against the learning opponent (co-adaptive)"
            )
            ax.errorbar(
                d["lam"] + shift,
                d["value"],
                yerr=np.nan_to_num(err),
                fmt=marker + "-",
                capsize=3,
                label=label,
            )
        ax.axhline(0, color="0.6", lw=0.8)
        ax.set(xlabel="λ", ylabel="success vs static − vs learning", title=title)
        ax.set_ylim(min(-0.1, ax.get_ylim()[0]), min(1.05, max(ax.get_ylim()[1], 0.1)))
        ax.legend(fontsize="small")
    fig.tight_layout()
    return fig


def goal_curve_figure(curves: pd.DataFrame):
    """Goal-recognition accuracy against the fraction of the path seen, one line per λ."""
    from matplotlib.figure import Figure

    data = curves[curves["training"] == "static"]
    fig = Figure(figsize=(6, 4))
    ax = fig.add_subplot()
    cmap = __import__("matplotlib").colormaps["viridis"]
    lams = sorted(data["lam"].unique())
    for k, lam in enumerate(lams):
        d = data[data["lam"] == lam].sort_values("fraction")
        ax.plot(
            d["fraction"],
            d["accuracy"],
            "-o",
            ms=3,
            color=cmap(k / max(len(lams) - 1, 1)),
            label=f"λ={lam:g}",
        )
    chance = data.groupby("fraction")["chance"].mean()
    ax.plot(chance.index, chance.to_numpy(), "k:", label="chance (consistent goals)")
    ax.set(
        xlabel="fraction of the path seen",
        ylabel="goal recognised (credit)",
        ylim=(0, 1.02),
        title="AGW: how soon an observer names the goal",
    )
    ax.legend(fontsize="small", ncol=2)
    fig.tight_layout()
    return fig


def horizon_figure(success: pd.DataFrame):
    """SaM: model gain (lead − rollout shark) against the look-ahead horizon, per λ."""
    from matplotlib.figure import Figure

    data = success[
        (success["domain"] == "sam")
        & (success["training"] == "static")
        & success["measure"].str.startswith("model gain@h")
    ].copy()
    data["h"] = data["measure"].str.split("@h").str[1].astype(int)
    fig = Figure(figsize=(6, 4))
    ax = fig.add_subplot()
    for lam, d in data.groupby("lam"):
        d = d.sort_values("h")
        err = np.vstack([d["value"] - d["ci_low"], d["ci_high"] - d["value"]])
        ax.errorbar(
            d["h"], d["value"], yerr=np.nan_to_num(err), fmt="o-", capsize=3, label=f"λ={lam:g}"
        )
    ax.axhline(0, color="0.6", lw=0.8)
    ax.set_xscale("log")
    hs = sorted(data["h"].unique())
    ax.set_xticks(hs, [str(h) for h in hs])
    ax.minorticks_off()
    ax.set(
        xlabel="horizon (steps of 0.1 s)",
        ylabel="model gain: win vs lead − win vs rollout",
        title="SaM: what the model adds",
    )
    ax.legend(fontsize="small")
    fig.tight_layout()
    return fig
