"""Equal results: sadrl's fast pipelines against the naive ones, trained to the end.

Three configurations train the same agents (λ = 0 and 0.5, five seeds, 3000 episodes)
and are evaluated on the same 300 episodes:

- ``naive``: what a user would write: SB3's DQN defaults, one env, the single-env wrapper;
- ``paper``: sadrl's reproduction settings (``experiments.agw.DQN_KWARGS``), one env;
- ``fast``: the fast path (``experiments.agw.fast_config``): 16 batched arenas, the
  lean DQN update (``--variant 'fast-sb3={"lean_update": false}'`` is SB3's update).

It prints, per configuration and λ, the final goal rate and deception (mean over seeds;
95 % intervals across seeds, the goal rate's on the logit scale so that it stays inside
[0, 1], deception's Student t) and the training wall time, and writes them to ``--csv``.
Finished runs under ``--out`` are found, not retrained, so a second call only
summarises:

    python benchmarks/equal_results.py --out runs/equal --csv results/bench/equal_results.csv

``--sam`` runs the Sharks and Minnows comparison instead, on the curriculum's first
stage (the stationary shark) so that the naive pipeline finishes in minutes: PPO with
SB3's defaults on one env against sadrl's SaM PPO (32 native arenas), λ = 0 and 0.5,
three seeds, 300,000 env steps each (early episodes run to the 6000-step limit, so an
episode budget would not bound the time), 300 sampled-action evaluation episodes:

    python benchmarks/equal_results.py --sam --out runs/equal-sam \\
        --csv results/bench/equal_results_sam.csv
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd

from sadrl.analysis import load_episodes
from sadrl.analysis.stats import mean_ci, rate_ci
from sadrl.experiments import sam
from sadrl.experiments.agw import DQN_KWARGS, ENV_ID, HORIZON, fast_config
from sadrl.runtime.storage import atomic_write_csv, read_json
from sadrl.runtime.sweep import run_sweep
from sadrl.training.config import TrainConfig
from sadrl.training.run import TRAIN_FILE

LAMS = (0.0, 0.5)
SEEDS = (0, 1, 2, 3, 4)
EPISODES = 3000
EVAL_EPISODES = 300


def configs(variants: dict[str, dict] | None = None) -> dict[str, list[TrainConfig]]:
    """The three configurations' runs, plus fast-path variants (name -> DQN overrides)."""
    one_env = TrainConfig.from_flat(
        env=ENV_ID, algo="dqn", reward="paper", timesteps=EPISODES * HORIZON, episodes=EPISODES
    )
    return {
        "naive": [one_env.replace(lam=lam, seed=s) for lam in LAMS for s in SEEDS],
        "paper": [
            one_env.replace(lam=lam, seed=s, algo_kwargs=DQN_KWARGS) for lam in LAMS for s in SEEDS
        ],
        "fast": [fast_config(seed=s, lam=lam, episodes=EPISODES) for lam in LAMS for s in SEEDS],
    } | {
        name: [
            (c := fast_config(seed=s, lam=lam, episodes=EPISODES)).replace(
                algo_kwargs={**c.algo_kwargs, **overrides}
            )
            for lam in LAMS
            for s in SEEDS
        ]
        for name, overrides in (variants or {}).items()
    }


SAM_STEPS = 300_000
SAM_SEEDS = (0, 1, 2)


def sam_configs() -> dict[str, list[TrainConfig]]:
    """Naive and tuned SaM PPO on the stationary-shark stage."""
    stage = {"shark_policy": "stationary"}
    naive = TrainConfig.from_flat(
        env=sam.ENV_ID, algo="ppo", reward="paper", timesteps=SAM_STEPS, env_kwargs=stage
    )
    return {
        "sam-naive": [naive.replace(lam=lam, seed=s) for lam in LAMS for s in SAM_SEEDS],
        "sam-tuned": [
            sam.base_config(seed=s, lam=lam).replace(timesteps=SAM_STEPS, env_kwargs=stage)
            for lam in LAMS
            for s in SAM_SEEDS
        ],
    }


def summarize(out: Path, names: list[str]) -> pd.DataFrame:
    """Per configuration and λ: evaluation goal rate and deception, training seconds."""
    rows = []
    for name in names:
        evals = load_episodes(out / name / "runs", "eval")
        by_run = evals.groupby(["run_id", "lam"])
        per_run = by_run[["success", "deception"]].mean()
        per_run["episodes"] = by_run.size()
        for lam, group in per_run.reset_index().groupby("lam"):
            row = {"config": name, "lam": lam, "seeds": len(group)}
            success = group["success"].astype(float).to_numpy()
            intervals = {
                "success": rate_ci(success, int(group["episodes"].min())),
                "deception": mean_ci(group["deception"].astype(float).to_numpy()),
            }
            for column, (mean, lo, hi) in intervals.items():
                row |= {column: mean, f"{column}_low": lo, f"{column}_high": hi}
            files = [out / name / "runs" / run / TRAIN_FILE for run in group["run_id"]]
            meta = [read_json(f) for f in files if f.is_file()]  # older runs have none
            seconds = sum(m["seconds"] for m in meta)
            row["train_seconds"] = seconds / len(meta) if meta else float("nan")
            row["train_steps_per_s"] = (
                sum(m["timesteps"] for m in meta) / seconds if meta else float("nan")
            )
            rows.append(row)
    return pd.DataFrame(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--csv", type=Path)
    parser.add_argument("--sam", action="store_true", help="the Sharks and Minnows comparison")
    parser.add_argument(
        "--variant",
        action="append",
        default=[],
        metavar="NAME=JSON",
        help='a fast-path variant, e.g. fast-g4=\'{"gradient_steps": 4, "batch_size": 64}\'',
    )
    parser.add_argument(
        "--config",
        action="append",
        default=[],
        metavar="NAME",
        help="train and report only these configurations (repeatable; default: all)",
    )
    args = parser.parse_args()
    variants = {v.split("=", 1)[0]: json.loads(v.split("=", 1)[1]) for v in args.variant}
    runs = sam_configs() if args.sam else configs(variants)
    if unknown := sorted(set(args.config) - set(runs)):
        parser.error(f"unknown configuration(s) {', '.join(unknown)}; known: {', '.join(runs)}")
    runs = {name: cfgs for name, cfgs in runs.items() if not args.config or name in args.config}
    for name, cfgs in runs.items():
        result = run_sweep(
            cfgs,
            args.out / name,
            eval_episodes=EVAL_EPISODES,
            deterministic=not args.sam,  # SaM's PPO is evaluated as trained, sampling
            progress=False,
        )
        if result.failed:
            raise SystemExit(f"{name}: {len(result.failed)} run(s) failed")
        print(f"{name}: {len(result.completed)} trained, {len(result.skipped)} found")
    table = summarize(args.out, list(runs))
    print(table.to_string(index=False, float_format="%.3f"))
    if args.csv:
        atomic_write_csv(args.csv, table)


if __name__ == "__main__":
    main()
