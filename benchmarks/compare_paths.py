"""Compare grid-world reproductions trained on different paths, seed by seed.

Each folder is a ``sadrl reproduce agw`` output with its ``runs/``. For every run it
takes the goal rate and deception of the final training episodes (the report's last
10 %) and of the evaluation episodes; then, per λ, each path's mean across seeds with a
95 % interval (rates on the logit scale, inside [0, 1]) and its difference from the
first folder's path paired by seed (the paths share seeds, so evaluation episodes),
with a t-interval and the paired p.

    python -m benchmarks.compare_paths paper=runs/agw-paper fast=runs/agw-paper-fast \\
        fast-episode=runs/agw-paper-fast-episode --csv results/bench/training_paths.csv

Prints one markdown table per measure; exit code 2 for bad input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from sadrl.analysis import load_episodes
from sadrl.analysis.stats import final_episodes, mean_ci, paired_difference, rate_ci
from sadrl.runtime.storage import atomic_write_text

__all__ = ["MEASURES", "compare", "main", "named_folders", "per_run"]

#: (column of :func:`per_run`, what it is, whether it is a rate)
MEASURES = (
    ("success_final", "goal rate, final training episodes", True),
    ("deception_final", "deception, final training episodes", False),
    ("success_eval", "goal rate, evaluation episodes", True),
    ("deception_eval", "deception, evaluation episodes", False),
)


def per_run(folder: Path) -> pd.DataFrame:
    """One row per run (λ, seed): the means of :data:`MEASURES` and the episode counts."""
    runs = folder / "runs"
    train, evals = load_episodes(runs, "train"), load_episodes(runs, "eval")
    if train.empty or evals.empty:
        raise FileNotFoundError(f"{folder} holds no training or no evaluation episodes")
    parts = []
    for frame, phase in ((train, "train"), (evals, "eval")):
        runs_per_key = frame.groupby(["lam", "seed"])["run_id"].nunique()
        if (runs_per_key > 1).any():
            lam, seed = runs_per_key[runs_per_key > 1].index[0]
            raise ValueError(
                f"{folder} holds more than one {phase} run for λ = {lam:g}, seed {seed} "
                "(runs of another config?): one run per (λ, seed) is compared"
            )
    for frame, phase in ((final_episodes(train), "final"), (evals, "eval")):
        g = frame.groupby(["lam", "seed"])
        part = g[["success", "deception"]].mean().add_suffix(f"_{phase}")
        part[f"n_{phase}"] = g.size()
        parts.append(part)
    return pd.concat(parts, axis=1).reset_index()


def compare(paths: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Long table: per path, λ and measure, the mean [interval] across seeds and the
    paired difference from the first path."""
    names = list(paths)
    ref = paths[names[0]].set_index(["lam", "seed"])
    rows = []
    for name in names:
        table = paths[name].set_index(["lam", "seed"])
        for lam in sorted(table.index.get_level_values("lam").unique()):
            here = table.xs(lam, level="lam")
            for column, _, rate in MEASURES:
                values = here[column].to_numpy()
                phase = column.rsplit("_", 1)[1]
                n = int(here[f"n_{phase}"].min())
                mean, lo, hi = rate_ci(values, n) if rate else mean_ci(values)
                row = {"path": name, "lam": lam, "measure": column, "n_seeds": len(values)}
                row.update({"mean": mean, "lo": lo, "hi": hi})
                if name != names[0] and lam in ref.index.get_level_values("lam"):
                    d = paired_difference(here[column], ref.xs(lam, level="lam")[column])
                    row.update(
                        {
                            "diff": d["difference"],
                            "diff_lo": d["lo"],
                            "diff_hi": d["hi"],
                            "p_paired": d["p_paired"],
                            "n_pairs": d["n_pairs"],
                        }
                    )
                rows.append(row)
    return pd.DataFrame(rows)


def markdown(table: pd.DataFrame, measure: str, title: str) -> str:
    """One measure as a λ-by-path markdown table (differences from the first path)."""
    part = table[table["measure"] == measure]
    names = list(dict.fromkeys(part["path"]))
    lines = [
        f"**{title}**: mean [95 % interval over seeds]; below a path, its difference "
        f"from `{names[0]}` paired by seed [t-interval]",
        "",
        "| λ | " + " | ".join(f"`{n}`" for n in names) + " |",
        "|---" * (len(names) + 1) + "|",
    ]
    for lam, rows in part.groupby("lam"):
        cells = []
        for name in names:
            r = rows[rows["path"] == name]
            if r.empty:
                cells.append("")
                continue
            r = r.iloc[0]
            cell = f"{r['mean']:.2f} [{r['lo']:.2f}, {r['hi']:.2f}]"
            if "diff" in r and pd.notna(r["diff"]):
                cell += f"<br>{r['diff']:+.2f} [{r['diff_lo']:+.2f}, {r['diff_hi']:+.2f}]"
                if r["n_pairs"] < r["n_seeds"]:  # the difference is over fewer seeds
                    cell += f" ({int(r['n_pairs'])} paired seeds)"
            cells.append(cell)
        lines.append(f"| {lam:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def named_folders(specs: list[str]) -> dict[str, Path]:
    """``NAME=FOLDER`` arguments as {name: folder}; a ValueError for a bad or repeated one."""
    folders: dict[str, Path] = {}
    for spec in specs:
        name, sep, folder = spec.partition("=")
        if not sep or not name or not folder:
            raise ValueError(f"{spec!r} is not NAME=FOLDER")
        if name in folders:
            raise ValueError(f"path name {name!r} given twice")
        folders[name] = Path(folder)
    return folders


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+", metavar="NAME=FOLDER")
    parser.add_argument("--csv", type=Path, help="write the long table here")
    args = parser.parse_args(argv)
    paths: dict[str, pd.DataFrame] = {}
    try:
        for name, folder in named_folders(args.folders).items():
            paths[name] = per_run(folder)
    except (ValueError, FileNotFoundError) as err:
        print(f"compare_paths: {err}", file=sys.stderr)
        return 2
    table = compare(paths)
    print("\n\n".join(markdown(table, m, title) for m, title, _ in MEASURES))
    if args.csv:
        atomic_write_text(args.csv, table.to_csv(index=False, float_format="%.4f"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
