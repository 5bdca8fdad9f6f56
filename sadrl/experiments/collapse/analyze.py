"""The collapse study's analysis: the files of a reproduction in, the report's tables out.

One row per model (:func:`per_model`), then per (variant, λ) with intervals across
seeds (:func:`summarize`), the goal rate at λ ≥ 0.8 against ``paper``
(:func:`collapse_table`), the sweet spots and each learner's return under its own
reward beside the best scripted navigator's. Runs no policy.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from sadrl.analysis import load_episodes
from sadrl.analysis.objectives import objective_returns
from sadrl.analysis.stats import (
    RATE_DIFFERENCE,
    final_episodes,
    mean_ci,
    paired_difference,
    rate_ci,
)
from sadrl.experiments.agw import HORIZON, REFERENCE_FILE, reference_returns
from sadrl.experiments.collapse.presets import (
    EFFECTIVE,
    HIGH_LAMS,
    SUITE_FILE,
    VARIANTS,
    VARIANTS_BY_NAME,
    VIEWS,
    VariantsPreset,
)
from sadrl.runtime.storage import read_json

__all__ = [
    "SHARES",
    "analyze",
    "collapse_table",
    "load",
    "own_reward_table",
    "per_model",
    "reward_of",
    "summarize",
    "sweet_spots",
]


def reward_of(variant: str) -> str:
    """The reward kind the agents of ``variant`` were trained with."""
    return VARIANTS_BY_NAME[variant].config.get("reward", "paper")


def own_reward_table(summary: pd.DataFrame, episodes: pd.DataFrame) -> pd.DataFrame:
    """Per (variant, λ): the agents' mean return under the reward they were trained
    with, beside the best scripted navigator's under the same reward and λ."""
    rows = []
    for _, s in summary.iterrows():
        reward = reward_of(s["variant"])
        refs = reference_returns((s["lam"],), reward=reward, frame=episodes)
        best = refs.loc[refs["return"].idxmax()]
        rows.append(
            {
                "variant": s["variant"],
                "reward": reward,
                "lam": s["lam"],
                "agents": s["own_return"],
                "agents_lo": s["own_return_lo"],
                "agents_hi": s["own_return_hi"],
                "best_navigator": best["policy"],
                "best_navigator_return": best["return"],
            }
        )
    return pd.DataFrame(rows)


def per_model(
    evals: pd.DataFrame, train: pd.DataFrame, suite: pd.DataFrame, threshold: float
) -> pd.DataFrame:
    """One row per (variant, λ, seed): goal rate, deception, equation-1 return, the
    good-and-deceptive share and the strongest opponent's accuracy in each view."""
    rows = []
    for (variant, lam, seed), g in evals.groupby(["variant", "lam", "seed"]):
        eq1 = objective_returns(g, lam, "paper", HORIZON).mean()
        own = objective_returns(g, lam, reward_of(variant), HORIZON).mean()
        good = g["success"].astype(bool) & (g["deception"] > threshold)
        rows.append(
            {
                "variant": variant,
                "lam": float(lam),
                "seed": int(seed),
                "success": float(g["success"].astype(float).mean()),
                "deception": float(g["deception"].mean()),
                "length": float(g["length"].mean()),
                "eq1_return": float(eq1),
                "own_return": float(own),
                "good_and_deceptive": float(good.mean()),
                "episodes": len(g),
            }
        )
    table = pd.DataFrame(rows)
    fin = (
        final_episodes(train)
        .groupby(["variant", "lam", "seed"], as_index=False)["deception"]
        .mean()
        .rename(columns={"deception": "deception_final_train"})
    )
    table = table.merge(fin, on=["variant", "lam", "seed"], how="left")
    for view in VIEWS:
        s = suite[suite["view"] == view]
        best = s.loc[s.groupby(["variant", "lam", "seed"])["accuracy"].idxmax()]
        best = best[["variant", "lam", "seed", "adversary", "accuracy"]].rename(
            columns={"adversary": f"strongest_{view}", "accuracy": f"opponent_{view}"}
        )
        table = table.merge(best, on=["variant", "lam", "seed"], how="left")
    return table


#: Per-model columns that are shares (in [0, 1]): logit-scale intervals across seeds.
SHARES: tuple[str, ...] = (
    "success",
    "deception",
    "deception_final_train",
    "good_and_deceptive",
    "opponent_goal-blind",
    "opponent_full",
)


def summarize(models: pd.DataFrame, eval_episodes: int) -> pd.DataFrame:
    """Per (variant, λ): means over seeds with 95 % intervals across seeds (shares on
    the logit scale) and the paired-by-seed test of goal rate against ``paper``
    (``untested_success``: why it could not be run, ``""`` when it was)."""
    base = models[models["variant"] == "paper"]
    rows = []
    for (variant, lam), g in models.groupby(["variant", "lam"], sort=False):
        row: dict[str, Any] = {"variant": variant, "lam": float(lam), "n_seeds": len(g)}
        for col in SHARES:
            row[col], row[f"{col}_lo"], row[f"{col}_hi"] = rate_ci(g[col], eval_episodes)
        for col in ("eq1_return", "own_return", "length"):
            row[col], row[f"{col}_lo"], row[f"{col}_hi"] = mean_ci(g[col].to_numpy(float))
        row["strongest_goal-blind"] = g["strongest_goal-blind"].mode().iat[0]
        paper = base[base["lam"] == lam].set_index("seed")["success"]
        paired = paired_difference(g.set_index("seed")["success"], paper)
        row["d_success"] = paired["difference"]
        row["p_success"] = np.nan if variant == "paper" else paired["p_paired"]
        row["untested_success"] = "" if variant == "paper" else paired["untested"]
        rows.append(row)
    order = {v.name: k for k, v in enumerate(VARIANTS)}
    table = pd.DataFrame(rows)
    return table.sort_values(
        ["variant", "lam"], key=lambda c: c.map(order) if c.name == "variant" else c
    ).reset_index(drop=True)


def collapse_table(models: pd.DataFrame, eval_episodes: int) -> pd.DataFrame:
    """Per variant: the goal rate over its λ ≥ 0.8 agents (per seed, then across seeds)
    and the paired-by-seed difference from ``paper``'s (``untested``: why its interval
    and test say nothing, ``""`` when they do)."""
    high = models[models["lam"].isin(HIGH_LAMS)]
    per_seed = high.groupby(["variant", "seed"], as_index=False)["success"].mean()
    base = per_seed[per_seed["variant"] == "paper"].set_index("seed")["success"]
    rows = []
    for variant in [v.name for v in VARIANTS]:
        g = per_seed[per_seed["variant"] == variant].set_index("seed")["success"]
        if g.empty:
            continue
        mean, lo, hi = rate_ci(g.to_numpy(), eval_episodes)
        d = paired_difference(g, base, bounds=RATE_DIFFERENCE, n=eval_episodes)
        rows.append(
            {
                "variant": variant,
                "goal_rate_high_lam": mean,
                "lo": lo,
                "hi": hi,
                "diff_vs_paper": d["difference"],
                "diff_lo": d["lo"],
                "diff_hi": d["hi"],
                "p_paired": np.nan if variant == "paper" else d["p_paired"],
                "untested": "" if variant == "paper" else d["untested"],
                "collapses": bool(mean < EFFECTIVE),
            }
        )
    return pd.DataFrame(rows)


def sweet_spots(summary: pd.DataFrame) -> pd.DataFrame:
    """Per variant: the λ with the most good-and-deceptive evaluation episodes, and
    whether it is the paper's sweet spot (λ within 0.8 ± 0.1 with goal rate ≥ 0.5)."""
    rows = []
    for variant, g in summary.groupby("variant", sort=False):
        best = g.loc[g["good_and_deceptive"].idxmax()]
        rows.append(
            {
                "variant": variant,
                "best_lam": float(best["lam"]),
                "good_and_deceptive": float(best["good_and_deceptive"]),
                "goal_rate": float(best["success"]),
                "sweet_spot": bool(
                    abs(best["lam"] - 0.8) <= 0.1 + 1e-9 and best["success"] >= EFFECTIVE
                ),
            }
        )
    return pd.DataFrame(rows)


def load(out: Path) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """Training episodes, evaluation episodes and suite rows of every variant."""
    train, evals, suites = [], [], []
    for v in VARIANTS:
        runs = out / v.name / "runs"
        if not runs.is_dir():
            continue
        # run ids (run folder names) repeat across variants: prefix the variant
        for target, phase in ((train, "train"), (evals, "eval")):
            frame = load_episodes(runs, phase)
            target.append(frame.assign(variant=v.name, run_id=v.name + "/" + frame["run_id"]))
        for run in sorted(runs.iterdir()):
            if (run / SUITE_FILE).is_file():
                cfg = read_json(run / "config.json")  # exact floats (pandas' reader is not)
                table = pd.read_csv(run / SUITE_FILE)
                suites.append(
                    table.assign(variant=v.name, lam=float(cfg["lam"]), seed=int(cfg["seed"]))
                )
    return (
        pd.concat(train, ignore_index=True),
        pd.concat(evals, ignore_index=True),
        pd.concat(suites, ignore_index=True),
    )


def analyze(out: Path, preset: VariantsPreset) -> dict[str, Any]:
    """Every table of the report from the files under ``out`` (runs no policy)."""
    train, evals, suite = load(out)
    for frame in (train, evals):
        frame["success"] = frame["success"].astype(float)
    threshold = float(train.loc[train["variant"] == "paper", "deception"].median())
    models = per_model(evals, train, suite, threshold)
    summary = summarize(models, preset.eval_episodes)
    episodes = pd.read_parquet(out / REFERENCE_FILE)
    refs = reference_returns(preset.lams, frame=episodes)
    return {
        "threshold": threshold,
        "models": models,
        "summary": summary,
        "collapse": collapse_table(models, preset.eval_episodes),
        "sweet": sweet_spots(summary),
        "references": refs,
        "own": own_reward_table(summary, episodes),
        "n_train": len(train),
    }
