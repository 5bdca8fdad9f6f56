"""The decoys study's compute: every reference plays and is scored on each (K, separation),
one Parquet table of episodes per reference, cached in the reproduction folder."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import pandas as pd

from sadrl.baselines import REFERENCES, play_references
from sadrl.errors import RunFailedError
from sadrl.experiments.decoys.presets import ENV_ID, DecoyPreset
from sadrl.judging.goals import goal_table
from sadrl.runtime.executors import Executor
from sadrl.runtime.storage import atomic_write_parquet

__all__ = ["ReferenceTask", "load", "missing", "reference_task", "run"]


@dataclass(frozen=True)
class ReferenceTask:
    """One reference on one (K, separation): its per-episode goal table."""

    path: str
    reference: str
    decoys: int
    separation: int
    episodes: int


def _stem(out: Path, reference: str, k: int, sep: int) -> Path:
    safe = reference.replace(" ", "_").replace("(", "").replace(")", "").replace("π", "pi")
    return out / "episodes" / f"K{k}_sep{sep}_{safe}.parquet"


def reference_task(task: ReferenceTask) -> str:
    """Play the reference and score its episodes; cached as Parquet."""
    env = gym.make(ENV_ID, decoys=task.decoys, decoy_separation=task.separation)
    planner = REFERENCES[task.reference](0)
    episodes = play_references(planner, env, range(task.episodes))
    env.close()
    table = goal_table(episodes, seed=0).assign(
        reference=task.reference, decoys=task.decoys, separation=task.separation
    )
    atomic_write_parquet(Path(task.path), table)
    return Path(task.path).name


def _tasks(out: Path, preset: DecoyPreset) -> list[ReferenceTask]:
    return [
        ReferenceTask(str(_stem(out, ref, k, sep)), ref, k, sep, preset.episodes)
        for k in preset.decoys
        for sep in preset.separations
        for ref in REFERENCES
    ]


def missing(out: Path, preset: DecoyPreset) -> list[str]:
    """The (reference, K, separation) tables ``out`` lacks."""
    return [Path(t.path).name for t in _tasks(out, preset) if not Path(t.path).is_file()]


def run(out: Path, preset: DecoyPreset, *, executor: Executor, progress: bool = True) -> int:
    """Play and score every reference not yet cached."""
    todo = [t for t in _tasks(out, preset) if not Path(t.path).is_file()]
    for task, outcome in executor.map_unordered(reference_task, todo):
        if not outcome.ok:
            raise RunFailedError(f"reference {task.reference} failed: {outcome.error}")
        if progress:
            print(f"decoys: {outcome.result}")
    return len(todo)


def load(out: Path, preset: DecoyPreset) -> pd.DataFrame:
    """Every reference's per-episode rows."""
    return pd.concat([pd.read_parquet(t.path) for t in _tasks(out, preset)], ignore_index=True)
