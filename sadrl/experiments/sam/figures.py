"""The Sharks and Minnows figures (paper Figures 6-7): one episode's paths and win
proportion against deception per checkpoint."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from sadrl.envs.sam_dynamics import SamParams
from sadrl.report import lam_colours, pyplot

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["covariance_ellipse", "plot_trajectory", "win_deception_figure"]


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
    plt = pyplot()
    from matplotlib.patches import Ellipse

    lams = sorted(points["lam"].unique())
    colours = lam_colours(lams)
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
        title="Checkpoints against the equal-speed shark (PPO, sampled actions)",
    )
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def plot_trajectory(
    minnow_xy: Any,
    shark_xy: Any,
    params: SamParams | None = None,
    outcome: float | None = None,
    title: str | None = None,
) -> Figure:
    """A matplotlib Figure of one episode's minnow and shark paths ((T, 2) arrays)."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, Rectangle

    p = params or SamParams()
    minnow, shark = np.asarray(minnow_xy, float), np.asarray(shark_xy, float)
    fig = Figure(figsize=(5, 5 * p.arena_height / p.arena_width))
    ax = fig.add_subplot()
    ax.add_patch(Rectangle((0, 0), p.arena_width, p.arena_height, fill=False, color="0.3"))
    ax.axvline(p.arena_width, color="tab:green", lw=3, label="goal wall")
    ax.plot(minnow[:, 0], minnow[:, 1], color="tab:blue", label="minnow")
    ax.plot(shark[:, 0], shark[:, 1], color="tab:red", label="shark")
    for path, colour in ((minnow, "tab:blue"), (shark, "tab:red")):
        ax.plot(*path[0], "o", color=colour, mfc="white")
        ax.plot(*path[-1], "o", color=colour)
    ax.add_patch(Circle(shark[-1], p.capture_radius, fill=False, ls="--", color="tab:red"))
    ax.set(xlim=(-1, p.arena_width + 1), ylim=(-1, p.arena_height + 1), aspect="equal")
    label = {1.0: " (goal)", 0.0: " (time-out)", -1.0: " (died)"}.get(outcome, "")  # type: ignore[arg-type]
    ax.set_title(title or f"Sharks and Minnows{label}")
    ax.legend(loc="upper left", fontsize="small")
    return fig
