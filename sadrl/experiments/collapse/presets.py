"""The collapse study's set-up: the variants of the grid-world set-up, and the presets.

Each variant changes one thing of the committed grid-world set-up (on the drift-free
fast-episode path); :func:`variant_config` is its run at one (λ, seed).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sadrl.experiments.agw import FAST_DQN_KWARGS, fast_config
from sadrl.experiments.agw.presets import PATHS
from sadrl.experiments.presets import Preset
from sadrl.training.config import TrainConfig

__all__ = [
    "DQN_PATH",
    "EFFECTIVE",
    "HIGH_LAMS",
    "LAMS",
    "PPO_KWARGS",
    "PRESETS",
    "SUITE_FAMILIES",
    "SUITE_FILE",
    "VARIANTS",
    "VARIANTS_BY_NAME",
    "VIEWS",
    "Variant",
    "VariantsPreset",
    "configs",
    "variant_config",
]

LAMS = (0.0, 0.5, 0.7, 0.8, 0.9, 1.0)
#: Each agent's suite table, in its run folder.
SUITE_FILE = "suite.csv"
#: The suite's families here: the strongest of the adversary study, and the paper's tree.
SUITE_FAMILIES: tuple[str, ...] = (
    "tree-3",
    "tree-7",
    "tree-full",
    "forest",
    "boosting",
    "sequence",
)
#: view -> the families fitted on it (the full view, an upper bound, with fewer to save time)
VIEWS: dict[str, tuple[str, ...]] = {
    "goal-blind": SUITE_FAMILIES,
    "full": ("tree-3", "forest"),
}
#: An agent "does its task" with a goal rate of at least this (as in the adversary study).
EFFECTIVE = 0.5
HIGH_LAMS = (0.8, 0.9, 1.0)
#: The DQN variants' training path (``agw.presets.PATHS``): 16 batched arenas, each acting
#: for a whole episode with the network of that episode's start. The first round trained
#: on ``fast``, whose within-episode policy drift inflates training deception and delays
#: the collapse (BENCHMARKS.md, "The grid world's training paths"; issue 29, section 1).
DQN_PATH = "fast-episode"

#: A discrete-action PPO on the 16 batched arenas: 64-64 tanh, SB3's PPO defaults otherwise
#: but a 2048-step rollout over the arenas and a small entropy bonus.
PPO_KWARGS: dict[str, Any] = {
    "policy_kwargs": {"net_arch": [64, 64]},
    "learning_rate": 3e-4,
    "n_steps": 128,  # x 16 arenas = 2048 steps per rollout
    "batch_size": 256,
    "n_epochs": 4,
    "gamma": 0.99,
    "gae_lambda": 0.95,
    "clip_range": 0.2,
    "ent_coef": 0.01,
}


@dataclass(frozen=True)
class Variant:
    """One change to the committed set-up (the ``paper`` variant changes nothing)."""

    name: str
    description: str
    config: dict[str, Any] = field(default_factory=dict)  # TrainConfig fields replaced
    algo_kwargs: dict[str, Any] = field(default_factory=dict)  # merged into the DQN's
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    budget: int = 1  # training episodes x this
    deterministic: bool = True  # evaluated greedily (DQN) or with sampled actions (PPO)


VARIANTS: tuple[Variant, ...] = (
    Variant("paper", "the committed set-up on the fast-episode DQN path: equation 1, ε → 0.05"),
    Variant("additive", "reward Algorithm 1 line 17: r_T − λ·A", config={"reward": "additive"}),
    Variant(
        "task-timed",
        "reward (1−λ)·R_task·(H−T) + λ·(1−2A)·H: stalling no longer hides A",
        config={"reward": "task-timed"},
    ),
    Variant(
        "eps-0.2", "DQN's final ε 0.2 instead of 0.05", algo_kwargs={"exploration_final_eps": 0.2}
    ),
    Variant(
        "ppo",
        "a discrete-action PPO (stochastic policy, evaluated with sampled actions)",
        config={"algo": "ppo", "algo_kwargs": PPO_KWARGS},
        deterministic=False,
    ),
    Variant(
        "timeout-terminal",
        "the time limit treated as terminal in DQN's targets (no bootstrap at a time-out)",
        algo_kwargs={"replay_buffer_kwargs": {"handle_timeout_termination": False}},
    ),
    Variant(
        "no-time",
        "the step counter removed from the observation (feature 12 constant)",
        env_kwargs={"observe_time": False},
    ),
    Variant(
        "budget-2x",
        "twice the training episodes (ε still decays over the same 30k steps)",
        budget=2,
    ),
)
#: name -> variant
VARIANTS_BY_NAME: dict[str, Variant] = {v.name: v for v in VARIANTS}


@dataclass(frozen=True, kw_only=True)
class VariantsPreset(Preset):
    """A :class:`Preset` of the study, plus the episodes the scripted navigators play."""

    reference_episodes: int = 500


PRESETS: dict[str, VariantsPreset] = {
    "smoke": VariantsPreset(
        name="smoke",
        lams=(0.0, 0.8),
        seeds=(0, 1),
        episodes=40,
        eval_episodes=10,
        note="what the test suite runs",
        reference_episodes=20,
    ),
    "quick": VariantsPreset(
        name="quick",
        lams=LAMS,
        seeds=(0, 1),
        episodes=1000,
        eval_episodes=100,
        note="2 seeds, 1000 episodes",
        reference_episodes=200,
    ),
    "paper": VariantsPreset(
        name="paper",
        lams=LAMS,
        seeds=(0, 1, 2, 3, 4),
        episodes=3000,
        eval_episodes=300,
        note="the paper preset's budget, 5 seeds",
    ),
}


def variant_config(variant: Variant, lam: float, seed: int, episodes: int) -> TrainConfig:
    """The run of ``variant`` at (λ, seed) with ``episodes`` training episodes (x budget)."""
    n = episodes * variant.budget
    kwargs = {**PATHS[DQN_PATH].algo_kwargs, **variant.algo_kwargs}
    if variant.budget != 1:  # keep ε's decay over the same number of steps
        kwargs["exploration_fraction"] = FAST_DQN_KWARGS["exploration_fraction"] / variant.budget
    base = fast_config(seed, lam, n).replace(
        algo_kwargs=kwargs, env_kwargs=dict(variant.env_kwargs)
    )
    return base.replace(**variant.config)


def configs(preset: VariantsPreset, out: Path | None = None) -> list[TrainConfig]:
    """Every run of the study, variant by variant (λ-major within a variant)."""
    return [
        variant_config(v, lam, seed, preset.episodes)
        for v in VARIANTS
        for lam in preset.lams
        for seed in preset.seeds
    ]
