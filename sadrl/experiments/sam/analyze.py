"""The Sharks and Minnows study's analysis: outcome shares per checkpoint, the
final-checkpoint summary, paired differences to the baseline, the claims, and sampled
against deterministic evaluation; plus the readers of what :func:`.compute.finish`
cached."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from sadrl.analysis.stats import (
    RATE_DIFFERENCE,
    bounded_mean_ci,
    holm,
    paired_by_seed,
    paired_p,
    rate_ci,
    untested_reason,
)
from sadrl.experiments.controls import read_cached, read_controls, read_std_control, require
from sadrl.experiments.sam.claims import paired_claim, quadrant_claim
from sadrl.experiments.sam.compute import DET_FILE, SAD_LAM, STD_FILE, final_checkpoint
from sadrl.experiments.sam.presets import SamPreset, configs
from sadrl.training.run import run_name

__all__ = [
    "analyze",
    "baseline_differences",
    "final_table",
    "load_noise",
    "noise_tables",
    "outcome_shares",
    "read_sam_controls",
]

#: :func:`baseline_differences`' columns, those of ``paired.csv``
PAIRED_COLUMNS = [
    "lam",
    "measure",
    "difference",
    "lo",
    "hi",
    "p_paired",
    "p_welch",
    "n_pairs",
    "untested",
]


def outcome_shares(frame: pd.DataFrame) -> pd.DataFrame:
    """Per run and checkpoint: win / survive / death proportions and mean deception."""
    f = frame.assign(
        win=frame["task_outcome"] > 0,
        survive=frame["task_outcome"] == 0,
        death=frame["task_outcome"] < 0,
    )
    keys = ["run_id", "lam", "seed", "checkpoint"]
    return f.groupby(keys, as_index=False)[["win", "survive", "death", "deception"]].mean()


def final_table(points: pd.DataFrame, episodes: int) -> pd.DataFrame:
    """Per λ at the final checkpoint: rates and deception (1 − Ā, in [0, 1]) with
    logit-scale intervals across seeds (inside [0, 1]); one value per seed."""
    rows = []
    for lam, g in final_checkpoint(points).groupby("lam"):
        row: dict[str, Any] = {"lam": float(lam), "n_seeds": len(g)}
        for col in ("win", "survive", "death", "deception"):
            row[col], row[f"{col}_lo"], row[f"{col}_hi"] = rate_ci(g[col], episodes)
        rows.append(row)
    return pd.DataFrame(rows)


def baseline_differences(last: pd.DataFrame, column: str, episodes: int) -> pd.DataFrame:
    """Per λ > 0: :func:`~sadrl.analysis.stats.paired_by_seed` of ``column`` (a rate or
    deception, over ``episodes`` a seed) against λ = 0, its interval inside [−1, 1], in
    the columns of ``paired.csv`` and the report (``measure`` added, the paired ``p``
    named ``p_paired``)."""
    last = last.assign(episodes=episodes)
    paired = paired_by_seed(last, column, by="lam", baseline=0.0, bounds=RATE_DIFFERENCE)
    paired = paired.rename(columns={"p": "p_paired"}).assign(measure=column)
    return paired[PAIRED_COLUMNS]


def with_holm(paired: pd.DataFrame) -> pd.DataFrame:
    """``paired`` with ``p_holm``: the paired p Holm-adjusted over all its rows (one
    family: the deception and win tests of the paper's claim)."""
    return paired.assign(p_holm=holm(paired["p_paired"].to_numpy(float)))


def analyze(evals: pd.DataFrame, episodes: int | None = None) -> dict[str, Any]:
    """Checkpoint table, per-λ final-checkpoint summary with intervals, and the claims."""
    points = outcome_shares(evals)
    episodes = episodes or int(evals.groupby(["run_id", "checkpoint"]).size().max())
    last = final_checkpoint(points)
    med_win, med_dec = points["win"].median(), points["deception"].median()
    dec = baseline_differences(last, "deception", episodes)
    win = baseline_differences(last, "win", episodes)
    claims = [quadrant_claim(points, med_win, med_dec), paired_claim(dec, win)]
    return {
        "points": points,
        "table": final_table(points, episodes),
        "claims": [c for c in claims if c is not None],
        "medians": (med_win, med_dec),
        "paired": with_holm(pd.concat([dec, win], ignore_index=True)),
    }


def _compare_row(lam: float, last: dict[str, pd.DataFrame], episodes: int) -> dict[str, Any]:
    """One λ's sampled and deterministic numbers (rates and deception on the logit
    scale) and their paired difference (its interval inside [−1, 1], paired p, ``untested``)."""
    row: dict[str, Any] = {"lam": float(lam)}
    both = []
    for way, frame in last.items():
        g = frame[frame["lam"] == lam].set_index("seed").sort_index()
        both.append(g)
        row[f"win_{way}"] = rate_ci(g["win"], episodes)
        row[f"deception_{way}"] = rate_ci(g["deception"], episodes)
    s_, d_ = both
    common = s_.index.intersection(d_.index)
    diff = d_.loc[common, "deception"] - s_.loc[common, "deception"]
    row["deception_det_minus_sampled"] = bounded_mean_ci(diff, *RATE_DIFFERENCE, n=episodes)
    row["p_paired"] = paired_p(d_.loc[common, "deception"], s_.loc[common, "deception"])
    row["untested"] = untested_reason(diff)
    return row


def noise_tables(
    sampled: pd.DataFrame, det: pd.DataFrame, std: pd.DataFrame, episodes: int
) -> dict[str, pd.DataFrame]:
    """Sampled against deterministic evaluation (final checkpoint) and the policy std.

    ``compare``: per λ, win and deception both ways (intervals across seeds) and the
    paired difference deterministic − sampled; ``vs_baseline``: each λ's paired
    deception difference to the baseline under each way; ``std``: per λ and checkpoint,
    the mean policy std of each action dimension over seeds; ``deterministic_points``:
    the deterministic evaluation's outcome shares and deception per run and checkpoint.
    """
    ways = {"sampled": outcome_shares(sampled), "deterministic": outcome_shares(det)}
    last = {k: final_checkpoint(v) for k, v in ways.items()}
    rows = [_compare_row(lam, last, episodes) for lam in sorted(last["sampled"]["lam"].unique())]
    vs = pd.concat(
        [
            baseline_differences(frame, "deception", episodes).assign(way=way)
            for way, frame in last.items()
        ],
        ignore_index=True,
    )
    dims = [c for c in std.columns if c.startswith("std_")]
    std_table = std.groupby(["lam", "checkpoint"], as_index=False)[dims].mean()
    return {
        "compare": pd.DataFrame(rows),
        "vs_baseline": vs,
        "std": std_table,
        "deterministic_points": ways["deterministic"],
    }


def read_sam_controls(
    out: Path, preset: SamPreset
) -> tuple[dict[float, pd.DataFrame], pd.DataFrame | None]:
    """The controls :func:`.compute.finish` cached: entropy-matched, policy-std-matched."""
    cfgs = configs(preset, out)
    return read_controls(out, cfgs, [SAD_LAM]), read_std_control(out, cfgs)


def load_noise(out: Path, preset: SamPreset) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Every run's deterministic evaluation episodes and policy stds (cached by
    :func:`.compute.finish`)."""
    runs = sorted(out / "runs" / run_name(c) for c in configs(preset, out))
    det = pd.concat([read_cached(r / DET_FILE) for r in runs], ignore_index=True)
    std = pd.concat([pd.read_csv(require(r / STD_FILE)) for r in runs], ignore_index=True)
    return det, std
