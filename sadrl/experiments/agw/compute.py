"""What the grid-world study runs: the sweep's configs, and every policy the report
needs after it (:func:`finish`), each cached in the reproduction folder."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import pandas as pd

from sadrl.baselines import RandomPolicy
from sadrl.errors import UnknownNameError
from sadrl.experiments.agw.analyze import analyze, control_lams, load
from sadrl.experiments.agw.presets import ENV_ID, HORIZON, PATHS
from sadrl.experiments.agw.references import REFERENCE_FILE, reference_episodes
from sadrl.experiments.controls import cache_parquet, run_controls
from sadrl.experiments.presets import Preset
from sadrl.runtime.evaluation import evaluate_model
from sadrl.training.config import TrainConfig

__all__ = ["RANDOM_FILE", "configs", "finish", "random_episodes"]

#: The random navigator's evaluation episodes (written by :func:`finish`).
RANDOM_FILE = "baselines/random_eval.parquet"


def configs(preset: Preset, out: Path | None = None) -> list[TrainConfig]:
    """The sweep's run configs: one per (λ, seed), trained on the preset's
    :data:`PATHS` entry (one env on the paper path, batched arenas on the others)."""
    if preset.path not in PATHS:
        raise UnknownNameError(
            f"unknown training path {preset.path!r}; choose one of {', '.join(PATHS)}"
        )
    path = PATHS[preset.path]
    base = TrainConfig.from_flat(
        env=ENV_ID,
        algo="dqn",
        reward="paper",
        timesteps=preset.episodes * HORIZON,
        episodes=preset.episodes,
        algo_kwargs=path.algo_kwargs,
    )
    if path.n_envs > 1:
        base = base.replace(vec_env="native", n_envs=path.n_envs)
    return [base.replace(lam=lam, seed=seed) for lam in preset.lams for seed in preset.seeds]


def random_episodes(preset: Preset) -> pd.DataFrame:
    """A random navigator on the evaluation episodes (the baseline's floor)."""
    config = configs(preset)[0].replace(lam=0.0)
    env = gym.make(ENV_ID)
    policy = RandomPolicy(env.observation_space, env.action_space)
    return evaluate_model(policy, config, preset.eval_episodes)


def finish(out: Path, preset: Preset, *, executor: Any = None, progress: bool = True) -> None:
    """After the sweep, every policy the report needs, each cached (so a second finish
    skips it), in this process and in this order: the entropy-matched controls, the
    random navigator, the scripted navigators."""
    train, evals = load(out)
    lams, _ = control_lams(analyze(train, evals))
    run_controls(
        out,
        configs(preset),
        evals,
        lams,
        eval_episodes=preset.eval_episodes,
        max_level=1.0,
        deterministic=True,
    )
    cache_parquet(out / RANDOM_FILE, lambda: random_episodes(preset))
    cache_parquet(out / REFERENCE_FILE, lambda: reference_episodes(preset.eval_episodes))
