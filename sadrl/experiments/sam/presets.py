"""The Sharks and Minnows study's scales and runs: presets, PPO settings, the shark
curriculum and the λ runs' configurations (paper §3.5.6)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sadrl.experiments.presets import Preset
from sadrl.training.config import TrainConfig
from sadrl.training.curriculum import Curriculum
from sadrl.training.run import run_name

__all__ = [
    "DETERMINISTIC_EVAL",
    "ENV_ID",
    "EVAL_CHECKPOINTS",
    "N_ENVS",
    "PAPER_LAMS",
    "PPO_KWARGS",
    "PRESETS",
    "STAGES",
    "SamPreset",
    "base_config",
    "configs",
    "curriculum",
    "run_dir",
]

ENV_ID = "sadrl/SharksAndMinnows-v0"
PAPER_LAMS = (0.0, 0.25, 0.5, 0.75)
N_ENVS = 32
EVAL_CHECKPOINTS = True
#: PPO's policy is stochastic; it is evaluated as trained (sampled actions)
DETERMINISTIC_EVAL = False

#: §3.5.6: actor and critic 64-64 tanh, clip 0.2, Adam lr 3e-4; the rest chosen here.
PPO_KWARGS: dict[str, Any] = {
    "policy_kwargs": {"net_arch": [64, 64]},  # SB3's PPO default activation is tanh
    "learning_rate": 3e-4,
    "clip_range": 0.2,
    "n_steps": 128,  # x 32 arenas = 4096 steps per rollout
    "batch_size": 512,
    "n_epochs": 5,
    "gamma": 0.995,
    "gae_lambda": 0.95,
    "ent_coef": 0.0,
}

STAGES: tuple[tuple[str, dict[str, Any]], ...] = (
    ("stationary", {"shark_policy": "stationary"}),
    ("slow", {"shark_policy": "pursuit", "shark_speed_fraction": 0.25}),
    ("half", {"shark_policy": "pursuit", "shark_speed_fraction": 0.5}),
    ("equal", {"shark_policy": "pursuit", "shark_speed_fraction": 1.0}),
)


@dataclass(frozen=True, kw_only=True)
class SamPreset(Preset):
    """A SaM scale: adds the curriculum's per-stage cap and the checkpoint count."""

    stage_max_episodes: int = 3000
    stage_window: int = 200
    checkpoints: int = 7


PRESETS: dict[str, SamPreset] = {
    "smoke": SamPreset(
        name="smoke",
        lams=(0.0, 0.5),
        seeds=(0, 1),
        episodes=64,
        eval_episodes=16,
        note="tests",
        stage_max_episodes=64,
        stage_window=32,
        checkpoints=2,
    ),
    "demo": SamPreset(
        name="demo",
        lams=PAPER_LAMS,
        seeds=(0, 1),
        episodes=600,
        eval_episodes=100,
        note="a few minutes",
        stage_max_episodes=400,
        stage_window=100,
        checkpoints=3,
    ),
    "quick": SamPreset(
        name="quick",
        lams=PAPER_LAMS,
        seeds=(0, 1, 2),
        episodes=1500,
        eval_episodes=100,
        note="3 seeds",
        stage_max_episodes=1500,
        stage_window=200,
        checkpoints=7,
    ),
    "paper": SamPreset(
        name="paper",
        lams=PAPER_LAMS,
        seeds=(0, 1, 2, 3, 4),
        episodes=5000,
        eval_episodes=300,
        note="the paper's scale",
        stage_max_episodes=3000,
        stage_window=200,
        checkpoints=7,
    ),
}


def curriculum(preset: SamPreset) -> Curriculum:
    """The four-stage shark curriculum; a stage ends at 80 % wins over its window."""
    return Curriculum(
        stages=tuple(s for _, s in STAGES),
        names=tuple(n for n, _ in STAGES),
        advance_at=0.8,
        window=preset.stage_window,
        max_episodes=preset.stage_max_episodes,
        chunk_steps=4096 * 4,
    )


def base_config(seed: int, lam: float = 0.0) -> TrainConfig:
    """sadrl's SaM PPO run: batched arenas, SAD-RL VecEnv wrapper, reward normalisation."""
    return TrainConfig.from_flat(
        env=ENV_ID,
        algo="ppo",
        lam=lam,
        reward="paper",
        seed=seed,
        vec_env="native",
        n_envs=N_ENVS,
        normalize_reward=True,
        timesteps=10**9,
        algo_kwargs=PPO_KWARGS,
    )


def configs(preset: SamPreset, out: Path) -> list[TrainConfig]:
    """The λ runs: each seed's base continued for ``episodes`` against the default shark."""
    return [
        base_config(seed).replace(
            lam=lam,
            init_model=str(out / "base" / f"seed{seed}" / "model.zip"),
            episodes=preset.episodes,
            checkpoints=preset.checkpoints,
            timesteps=preset.episodes * 2000,
        )
        for lam in preset.lams
        for seed in preset.seeds
    ]


def run_dir(out: Path, lam: float, seed: int, preset: SamPreset) -> Path:
    """The folder of the λ run of ``seed`` under ``out``."""
    cfg = next(c for c in configs(preset, out) if c.lam == lam and c.seed == seed)
    return out / "runs" / run_name(cfg)
