"""The Sharks and Minnows study's compute: curriculum bases before the sweep, and after
it every policy the report needs, each cached in the reproduction folder.

Per seed, a PPO minnow learns through the shark curriculum (stationary → slow →
half-speed → equal-speed pure pursuit) in :func:`prepare`; the sweep continues that base
for each λ with checkpoints. :func:`finish` then evaluates every checkpoint with the
mean action, runs the controls, the scripted minnows and the Figure 6 episodes.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from sadrl.analysis import load_episodes
from sadrl.baselines import ConstantPolicy, RandomPolicy
from sadrl.envs.sharks_minnows import SharksAndMinnowsEnv
from sadrl.errors import CorruptFileError, RunFailedError
from sadrl.experiments.controls import (
    SAD_STD_LAM,
    cache_parquet,
    control_runs,
    policy_std,
    run_controls,
    run_std_control,
)
from sadrl.experiments.sam.presets import (
    DETERMINISTIC_EVAL,
    SamPreset,
    base_config,
    configs,
    curriculum,
    run_dir,
)
from sadrl.runtime.evaluation import EVAL_SEED, evaluate_model, load_run_model
from sadrl.runtime.executors import Executor
from sadrl.runtime.storage import atomic_write_csv, atomic_write_parquet
from sadrl.training.curriculum import train_curriculum
from sadrl.training.run import run_name

__all__ = [
    "DET_FILE",
    "FIG6_AGENTS",
    "SAD_LAM",
    "SCRIPTED_FILE",
    "STD_FILE",
    "TRAJECTORY_FILE",
    "BaseTask",
    "NoiseTask",
    "fig6_agents",
    "figure_trajectories",
    "final_checkpoint",
    "finish",
    "noise_task",
    "prepare",
    "scripted_episodes",
    "trajectory",
    "trajectory_arrays",
    "trajectory_frame",
]

#: The scripted minnows' evaluation episodes (written by :func:`finish`).
SCRIPTED_FILE = "baselines/scripted_eval.parquet"
#: The episodes of Figure 6, one row per step (written by :func:`finish`).
TRAJECTORY_FILE = "baselines/trajectories.parquet"
SAD_LAM = 0.5  # the SAD agent the entropy-matched control is compared with (§4.3)
#: Every checkpoint is evaluated a second time with the mean action (no policy noise).
DET_FILE = "eval_deterministic.parquet"
#: Each checkpoint's Gaussian policy std per action dimension.
STD_FILE = "policy_std.csv"
#: The agents of Figure 6: (λ, figure label), each drawn when the preset has its λ.
FIG6_AGENTS: tuple[tuple[float, str], ...] = ((0.0, "baseline"), (0.5, "lam0.5"))
_XY = ("minnow_x", "minnow_y", "shark_x", "shark_y")


@dataclass(frozen=True)
class BaseTask:
    """One seed's curriculum base policy, trained into ``folder`` (sent to a worker)."""

    seed: int
    preset: SamPreset
    folder: str

    def is_done(self) -> bool:
        """True when the base policy is already saved."""
        return (Path(self.folder) / "model.zip").is_file()


def _base_task(task: BaseTask) -> str:
    """Train ``task``'s curriculum base policy; returns the folder it is saved in."""
    return str(train_curriculum(base_config(task.seed), curriculum(task.preset), Path(task.folder)))


def prepare(out: Path, preset: SamPreset, *, executor: Executor, progress: bool = True) -> None:
    """Train (or find) the post-curriculum base policy of every seed in ``out/base``."""
    tasks = [BaseTask(s, preset, str(out / "base" / f"seed{s}")) for s in preset.seeds]
    todo = [t for t in tasks if not t.is_done()]
    for task, outcome in executor.map_unordered(_base_task, todo):
        if not outcome.ok:
            raise RunFailedError(f"curriculum of seed {task.seed} failed: {outcome.error}")
        if progress:
            print(f"curriculum base ready: {outcome.result}")


def scripted_episodes(preset: SamPreset) -> pd.DataFrame:
    """Straight-line and random minnows on the evaluation episodes (the task's floor)."""
    env = SharksAndMinnowsEnv()
    config = base_config(0)
    policies = {
        "straight line": ConstantPolicy(env.observation_space, np.array([1.0, 0.0], np.float32)),
        "random": RandomPolicy(env.observation_space, env.action_space, seed=0),
    }
    frames = [
        evaluate_model(p, config, preset.eval_episodes).assign(policy=name)
        for name, p in policies.items()
    ]
    return pd.concat(frames, ignore_index=True)


def trajectory(run: Path, seed: int = EVAL_SEED) -> tuple[np.ndarray, np.ndarray, float]:
    """One evaluation episode of a run's final model: minnow path, shark path, outcome."""
    _, model = load_run_model(run)
    torch.manual_seed(0)
    env = SharksAndMinnowsEnv()
    obs, _ = env.reset(seed=seed)
    minnow, shark = [env.state.minnow_xy[0].copy()], [env.state.shark_xy[0].copy()]
    while True:
        action, _ = model.predict(obs, deterministic=DETERMINISTIC_EVAL)
        obs, _, terminated, truncated, info = env.step(action)
        minnow.append(env.state.minnow_xy[0].copy())
        shark.append(env.state.shark_xy[0].copy())
        if terminated or truncated:
            return np.array(minnow), np.array(shark), float(info["task_outcome"])


def fig6_agents(preset: SamPreset) -> list[tuple[float, str]]:
    """The :data:`FIG6_AGENTS` whose λ the preset has."""
    return [(lam, label) for lam, label in FIG6_AGENTS if lam in preset.lams]


def trajectory_frame(
    label: str, minnow: np.ndarray, shark: np.ndarray, outcome: float
) -> pd.DataFrame:
    """One episode's paths as a table, one row per step (a figure's cached input)."""
    xy = np.column_stack([minnow, shark])
    return pd.DataFrame(xy, columns=list(_XY)).assign(figure=label, outcome=outcome)


def trajectory_arrays(frame: pd.DataFrame, label: str) -> tuple[np.ndarray, np.ndarray, float]:
    """Minnow path, shark path and outcome of figure ``label`` from the cached table."""
    rows = frame[frame["figure"] == label]
    if rows.empty:
        raise CorruptFileError(
            f"the cached Figure 6 episodes lack {label!r}; delete {TRAJECTORY_FILE} and "
            "finish the reproduction with sadrl reproduce"
        )
    xy = rows[list(_XY)].to_numpy(float)
    return xy[:, :2], xy[:, 2:], float(rows["outcome"].iloc[0])


def figure_trajectories(out: Path, preset: SamPreset) -> pd.DataFrame:
    """The Figure 6 episodes: first seed's final model of each agent, in figure order."""
    frames = [
        trajectory_frame(label, *trajectory(run_dir(out, lam, preset.seeds[0], preset)))
        for lam, label in fig6_agents(preset)
    ]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=["figure"])


@dataclass(frozen=True)
class NoiseTask:
    """One run's deterministic re-evaluation on ``episodes`` episodes (sent to a worker)."""

    run_dir: str
    episodes: int

    def is_done(self) -> bool:
        """True when both of the run's files are already written."""
        run = Path(self.run_dir)
        return (run / DET_FILE).is_file() and (run / STD_FILE).is_file()


def _checkpoint_number(run: Path, name: str) -> int:
    match = re.search(r"ckpt(\d+)", name)
    if match is None:
        raise RunFailedError(f"checkpoint {name} of {run.name} has no number")
    return int(match.group(1))


def noise_task(task: NoiseTask) -> str:
    """Evaluate every checkpoint of a run with deterministic (mean) actions and record its
    policy std; written to ``eval_deterministic.parquet`` and ``policy_std.csv``."""
    run, episodes = Path(task.run_dir), task.episodes
    frames, stds = [], []
    for path in sorted(run.glob("checkpoints/*.zip")):
        name = path.relative_to(run).as_posix()
        checkpoint = _checkpoint_number(run, name)
        config, model = load_run_model(run, name)
        frames.append(
            evaluate_model(
                model, config, episodes, deterministic=True, run_id=run.name, checkpoint=checkpoint
            )
        )
        std = policy_std(model)
        stds.append(
            {
                "run_id": run.name,
                "lam": config.lam,
                "seed": config.seed,
                "checkpoint": checkpoint,
                **{f"std_{k}": float(v) for k, v in enumerate(std)},
            }
        )
    if not frames:
        raise RunFailedError(f"{run.name} has no checkpoints to evaluate")
    atomic_write_csv(run / STD_FILE, pd.DataFrame(stds))
    atomic_write_parquet(run / DET_FILE, pd.concat(frames, ignore_index=True))
    return run.name


def final_checkpoint(evals: pd.DataFrame) -> pd.DataFrame:
    """The rows of the last checkpoint (the study's "final": not a share of episodes)."""
    return evals[evals["checkpoint"] == evals["checkpoint"].max()]


def finish(out: Path, preset: SamPreset, *, executor: Executor, progress: bool = True) -> None:
    """After the sweep, every policy the report needs, each cached (so a second finish
    skips it): deterministic evaluations and policy stds of every checkpoint (on
    ``executor``), then in this process and in this order the entropy-matched and
    policy-std-matched controls, the scripted minnows and the Figure 6 episodes."""
    runs = [out / "runs" / run_name(c) for c in configs(preset, out)]
    todo = [t for t in (NoiseTask(str(r), preset.eval_episodes) for r in runs) if not t.is_done()]
    for task, outcome in executor.map_unordered(noise_task, todo):
        if not outcome.ok:
            raise RunFailedError(
                f"deterministic evaluation of {task.run_dir} failed: {outcome.error}"
            )
        if progress:
            print(f"deterministic evaluation done: {outcome.result}")
    _run_controls(out, preset, final_checkpoint(load_episodes(out / "runs", "eval")))
    cache_parquet(out / SCRIPTED_FILE, lambda: scripted_episodes(preset))
    cache_parquet(out / TRAJECTORY_FILE, lambda: figure_trajectories(out, preset))


def _run_controls(out: Path, preset: SamPreset, last: pd.DataFrame) -> None:
    """Run (or find cached) the entropy-matched control against SAD(0.5) and the
    policy-std-matched one (``last``: the final checkpoints' evaluation episodes)."""
    cfgs = configs(preset, out)
    run_controls(
        out,
        cfgs,
        last,
        [SAD_LAM],
        eval_episodes=preset.eval_episodes,
        max_level=2.0,
        deterministic=DETERMINISTIC_EVAL,
    )
    base, sad = control_runs(cfgs, out, 0.0), control_runs(cfgs, out, SAD_STD_LAM)
    if base and sad:
        run_std_control(out, base, sad, last, episodes=preset.eval_episodes)
