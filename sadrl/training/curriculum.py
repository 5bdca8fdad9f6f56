"""Curriculum training (paper §3.5.5): a sequence of opponent stages, advanced on a criterion.

The stage rule is a pure function; :func:`train_curriculum` trains one model through
all stages on the env's native VecEnv (changing the opponent with ``set_params``)
and leaves a base folder (model, reward statistics, episodes, stage log) written
under a temporary name and renamed when complete.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from sadrl.errors import InvalidParameterError
from sadrl.runtime.storage import atomic_write_json, atomic_write_parquet, building_folder
from sadrl.training.algorithms import make_model
from sadrl.training.callbacks import SadrlCallback
from sadrl.training.config import TrainConfig
from sadrl.training.factory import make_vec_env
from sadrl.training.run import save_model
from sadrl.wrappers.recording import EpisodeRecorder

__all__ = ["Curriculum", "should_advance", "train_curriculum"]


@dataclass(frozen=True)
class Curriculum:
    """Stages (env parameter overrides) and the rule that moves from one to the next.

    A stage ends when the success rate over its last ``window`` episodes reaches
    ``advance_at``, or after ``max_episodes`` episodes in the stage, whichever comes
    first. The last stage ends the same way; then the policy is the base.
    """

    stages: tuple[dict[str, Any], ...]
    advance_at: float = 0.8
    window: int = 200
    max_episodes: int = 3000
    chunk_steps: int = 16_384
    names: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        if not self.stages:
            raise InvalidParameterError("a curriculum needs at least one stage")
        if not 0.0 < self.advance_at <= 1.0:
            raise InvalidParameterError(f"advance_at must be in (0, 1], got {self.advance_at}")
        if self.window < 1 or self.max_episodes < self.window:
            raise InvalidParameterError("need 1 <= window <= max_episodes")


def should_advance(successes: Sequence[bool], curriculum: Curriculum) -> bool:
    """True when a stage with these episode successes (in order) is finished."""
    if len(successes) >= curriculum.max_episodes:
        return True
    if len(successes) < curriculum.window:
        return False
    return float(np.mean(successes[-curriculum.window :])) >= curriculum.advance_at


def train_curriculum(config: TrainConfig, curriculum: Curriculum, out: Path | str) -> Path:
    """Train ``config``'s model through every stage; leaves ``out`` with the base policy."""
    out = Path(out)
    if (out / "model.zip").is_file():
        return out
    venv = make_vec_env(config)
    native = venv.unwrapped  # the batched env itself, under the wrappers
    try:
        with building_folder(out) as tmp:
            model = make_model(
                config.algo,
                venv,
                seed=config.seed,
                algo_kwargs=config.algo_kwargs,
                device=config.device,
            )
            log = []
            frames = []
            for k, stage in enumerate(curriculum.stages):
                name = curriculum.names[k] if curriculum.names else f"stage{k}"
                native.set_params(**stage)
                recorder = EpisodeRecorder(
                    run_id=out.name,
                    env=config.env,
                    algo=config.algo,
                    lam=config.lam,
                    seed=config.seed,
                    phase=f"curriculum:{name}",
                )
                start = model.num_timesteps
                while True:
                    model.learn(
                        curriculum.chunk_steps,
                        callback=SadrlCallback(recorder),
                        reset_num_timesteps=False,
                    )
                    successes = [bool(r["success"]) for r in recorder.rows]
                    if should_advance(successes, curriculum):
                        break
                window = successes[-curriculum.window :]
                log.append(
                    {
                        "stage": name,
                        "params": stage,
                        "episodes": len(successes),
                        "timesteps": model.num_timesteps - start,
                        "final_success_rate": float(np.mean(window)),
                        "reached_criterion": float(np.mean(window)) >= curriculum.advance_at,
                    }
                )
                frames.append(recorder.to_frame())
            save_model(model, tmp)
            atomic_write_parquet(tmp / "episodes.parquet", pd.concat(frames, ignore_index=True))
            atomic_write_json(tmp / "curriculum.json", {"stages": log, "config": config.to_dict()})
    finally:
        venv.close()
    return out
