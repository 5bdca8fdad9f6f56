"""Does equation 1's break-even deception separate the grid-world runs that collapse?

Under equation 1 an episode that reaches the goal pays ``(H - T) * [(1 - λ) + λ (2D - 1)]``,
positive only when its deception ``D`` exceeds ``1 - 1 / (2λ)``. For every run at the
given λ this takes the mean deception of its goal-reaching training episodes in a window
of episodes, sets it against that threshold, and counts the runs that collapse (final
goal rate below 0.5) on each side:

    python -m benchmarks.collapse_threshold paper=runs/agw-paper fast=runs/agw-paper-fast \\
        --lams 0.7 0.8 0.9 --window 200 600 --window 600 1200
"""

from __future__ import annotations

import argparse
import sys

import pandas as pd

from benchmarks.compare_paths import named_folders
from sadrl.analysis import load_episodes
from sadrl.analysis.stats import final_episodes

__all__ = ["break_even", "main", "threshold_table"]


def break_even(lam: float) -> float:
    """The deception above which equation 1 pays a goal-reaching episode at ``lam``."""
    return 1.0 - 1.0 / (2.0 * lam)


def threshold_table(train: pd.DataFrame, window: tuple[int, int]) -> pd.DataFrame:
    """Per run: the mean deception of its goal-reaching episodes in ``window``, whether it
    is above the break-even deception, and whether the run collapses."""
    lo, hi = window
    final = final_episodes(train).groupby(["lam", "seed"])["success"].mean()
    part = train[(train["episode"] >= lo) & (train["episode"] < hi)]
    goal = part[part["success"].astype(bool)].groupby(["lam", "seed"])["deception"].mean()
    table = pd.DataFrame({"goal_deception": goal, "final_goal_rate": final}).dropna()
    lams = table.index.get_level_values("lam").to_numpy(dtype=float)
    table["above_break_even"] = table["goal_deception"].to_numpy() > [break_even(x) for x in lams]
    table["collapsed"] = table["final_goal_rate"] < 0.5
    return table.reset_index()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+", metavar="NAME=FOLDER")
    parser.add_argument("--lams", nargs="+", type=float, default=[0.7, 0.8, 0.9])
    parser.add_argument("--window", nargs=2, type=int, action="append", metavar=("FROM", "TO"))
    args = parser.parse_args(argv)
    try:
        folders = named_folders(args.folders)
    except ValueError as err:
        print(f"collapse_threshold: {err}", file=sys.stderr)
        return 2
    frames = []
    for name, folder in folders.items():
        train = load_episodes(folder / "runs", "train")
        frames.append(train[train["lam"].isin(args.lams)].assign(path=name))
    train = pd.concat(frames, ignore_index=True)
    for window in args.window or [(200, 600)]:
        rows = pd.concat(
            threshold_table(g, tuple(window)).assign(path=p) for p, g in train.groupby("path")
        )
        print(f"training episodes {window[0]}-{window[1]}: runs by side of the break-even")
        print(pd.crosstab([rows["lam"], rows["above_break_even"]], rows["collapsed"]), "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
