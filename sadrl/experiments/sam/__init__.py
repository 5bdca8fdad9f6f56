"""The Sharks and Minnows experiment (paper §3.5, §4.2, Figures 6-7).

Per seed, a PPO minnow learns through the shark curriculum (stationary → slow →
half-speed → equal-speed pure pursuit); that base policy is continued for each λ
with checkpoints, and every checkpoint is evaluated against the equal-speed shark.
Every policy is run by the sweep or by :func:`finish`, which caches what it plays in
the reproduction folder; :func:`write_report` only reads.

Modules: :mod:`.presets` (scales, PPO settings, the runs), :mod:`.compute` (curriculum
bases, deterministic re-evaluation, controls, cached episodes), :mod:`.analyze` and
:mod:`.claims` (tables and the paper's claims), :mod:`.report` and :mod:`.figures`.
"""

from __future__ import annotations

from sadrl.experiments.base import sweep_experiment
from sadrl.experiments.sam.analyze import (
    baseline_differences,
    final_table,
    load_noise,
    noise_tables,
    outcome_shares,
)
from sadrl.experiments.sam.claims import WIN_MARGIN
from sadrl.experiments.sam.compute import (
    DET_FILE,
    FIG6_AGENTS,
    SAD_LAM,
    SCRIPTED_FILE,
    STD_FILE,
    TRAJECTORY_FILE,
    BaseTask,
    NoiseTask,
    figure_trajectories,
    finish,
    noise_task,
    prepare,
    scripted_episodes,
    trajectory,
    trajectory_arrays,
    trajectory_frame,
)
from sadrl.experiments.sam.figures import covariance_ellipse, plot_trajectory, win_deception_figure
from sadrl.experiments.sam.presets import (
    DETERMINISTIC_EVAL,
    ENV_ID,
    EVAL_CHECKPOINTS,
    N_ENVS,
    PAPER_LAMS,
    PPO_KWARGS,
    PRESETS,
    STAGES,
    SamPreset,
    base_config,
    configs,
    curriculum,
)
from sadrl.experiments.sam.report import write_report

__all__ = [
    "DETERMINISTIC_EVAL",
    "DET_FILE",
    "ENV_ID",
    "EVAL_CHECKPOINTS",
    "EXPERIMENT",
    "FIG6_AGENTS",
    "N_ENVS",
    "PAPER_LAMS",
    "PPO_KWARGS",
    "PRESETS",
    "SAD_LAM",
    "SCRIPTED_FILE",
    "STAGES",
    "STD_FILE",
    "TRAJECTORY_FILE",
    "WIN_MARGIN",
    "BaseTask",
    "NoiseTask",
    "SamPreset",
    "base_config",
    "baseline_differences",
    "configs",
    "covariance_ellipse",
    "curriculum",
    "figure_trajectories",
    "final_table",
    "finish",
    "load_noise",
    "noise_tables",
    "noise_task",
    "outcome_shares",
    "plot_trajectory",
    "prepare",
    "scripted_episodes",
    "trajectory",
    "trajectory_arrays",
    "trajectory_frame",
    "win_deception_figure",
    "write_report",
]

#: what ``sadrl reproduce sam`` runs
EXPERIMENT = sweep_experiment(
    PRESETS,
    configs,
    write_report,
    prepare=prepare,
    finish=finish,
    eval_checkpoints=EVAL_CHECKPOINTS,
    deterministic=DETERMINISTIC_EVAL,
)
