"""Evaluate trained models: N fresh episodes through the same SAD-RL wrapper.

Every model of a sweep is evaluated on the same episode seeds, so differences
between models are not differences between start states.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd
import torch

from sadrl.io import atomic_write_parquet, read_json
from sadrl.recording import EpisodeRecorder
from sadrl.training.algorithms import ALGORITHMS
from sadrl.training.config import TrainConfig
from sadrl.training.factory import make_env

__all__ = ["EVAL_FILE", "EVAL_SEED", "evaluate_model", "evaluate_run"]

EVAL_FILE = "eval_episodes.parquet"
#: First episode seed of every evaluation (far from the training seeds).
EVAL_SEED = 1_000_000


def evaluate_model(
    model: Any,
    config: TrainConfig,
    episodes: int,
    *,
    deterministic: bool = True,
    run_id: str | None = None,
    checkpoint: int | None = None,
) -> pd.DataFrame:
    """Run ``episodes`` episodes of ``model`` on ``config``'s wrapped env; one row each."""
    env = make_env(config)()
    recorder = EpisodeRecorder(
        run_id=run_id,
        env=config.env,
        algo=config.algo,
        lam=config.lam,
        seed=config.seed,
        phase="eval",
        checkpoint=checkpoint,
    )
    try:
        for k in range(episodes):
            obs, _ = env.reset(seed=EVAL_SEED + k)
            while True:
                action, _ = model.predict(obs, deterministic=deterministic)
                obs, _, terminated, truncated, info = env.step(action)
                if terminated or truncated:
                    recorder.add(info)
                    break
    finally:
        env.close()
    return recorder.to_frame()


def evaluate_run(run_dir: Path | str, episodes: int, *, deterministic: bool = True) -> Path:
    """Evaluate a finished run folder's final model; writes ``eval_episodes.parquet`` there."""
    torch.set_num_threads(1)
    run_dir = Path(run_dir)
    config = TrainConfig.from_dict(read_json(run_dir / "config.json"))
    model = ALGORITHMS[config.algo][0].load(run_dir / "model.zip", device="cpu")
    frame = evaluate_model(
        model, config, episodes, deterministic=deterministic, run_id=run_dir.name
    )
    return atomic_write_parquet(run_dir / EVAL_FILE, frame)
