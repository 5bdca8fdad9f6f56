"""The grid world's set-up: the env, the DQN settings, the training paths and the presets.

What the study trains and at which scale; :mod:`.compute` turns a preset into runs.
Other studies on the grid world (collapse, opponents, memory) build on these names.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from sadrl.experiments.presets import Preset
from sadrl.training.config import TrainConfig
from sadrl.training.fast_dqn import EPISODE_POLICY_FLAG

__all__ = [
    "DQN_KWARGS",
    "ENV_ID",
    "FAST_DQN_KWARGS",
    "FAST_N_ENVS",
    "HORIZON",
    "PAPER_LAMS",
    "PATHS",
    "PRESETS",
    "TrainingPath",
    "fast_config",
]

ENV_ID = "sadrl/AdversarialGridWorld-v0"
HORIZON = 100
PAPER_LAMS = (0.0, 0.2, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)

#: §3.4.4: MLP 64-64 ReLU, Adam lr 1e-3, ε-greedy; the rest chosen here (see README).
DQN_KWARGS: dict[str, Any] = {
    "policy_kwargs": {"net_arch": [64, 64]},
    "learning_rate": 1e-3,
    "buffer_size": 50_000,
    "learning_starts": 1_000,
    "batch_size": 64,
    "gamma": 0.99,
    "train_freq": 4,
    "gradient_steps": 1,
    "target_update_interval": 1_000,
    "exploration_initial_eps": 1.0,
    "exploration_final_eps": 0.05,
    # ε decays over the first 10 % of the step cap (episodes x H): 30k steps at 3000 episodes
    "exploration_fraction": 0.1,
}

#: The fast path (sadrl bench, BENCHMARKS.md): 16 batched arenas, and the same updates
#: per transition as above (4 updates of 64 samples per 16 transitions). One update of
#: 256 samples per 16 transitions was faster but learned less in 3000 episodes (see
#: BENCHMARKS.md, "Equal results"). Every DQN run trains with sadrl's LeanDQN (SB3's DQN
#: with the same updates and random draws, less work per update: training/fast_dqn.py).
FAST_N_ENVS = 16
FAST_DQN_KWARGS: dict[str, Any] = {
    **DQN_KWARGS,
    "train_freq": 1,
    "gradient_steps": 4,
    "batch_size": 64,
}


def fast_config(seed: int, lam: float, episodes: int) -> TrainConfig:
    """The grid-world DQN run on the fast path: the native batched VecEnv."""
    return TrainConfig.from_flat(
        env=ENV_ID,
        algo="dqn",
        lam=lam,
        reward="paper",
        seed=seed,
        timesteps=episodes * HORIZON,
        episodes=episodes,
        vec_env="native",
        n_envs=FAST_N_ENVS,
        algo_kwargs=FAST_DQN_KWARGS,
    )


@dataclass(frozen=True, kw_only=True)
class TrainingPath:
    """One way to train the sweep's runs: how many arenas step together, and the DQN
    settings that keep the updates per transition of the paper path's."""

    n_envs: int
    algo_kwargs: dict[str, Any]
    note: str


#: The ways a preset's runs can train (``Preset.path``). All keep the paper path's
#: updates per transition; they differ in the updates an episode sees, and ``*-episode``
#: freezes each episode's acting network (``LeanDQN(act_per_episode=True)``): the test
#: of within-episode policy drift (BENCHMARKS.md, "The grid world's training paths").
PATHS: dict[str, TrainingPath] = {
    "paper": TrainingPath(n_envs=1, algo_kwargs=DQN_KWARGS, note=""),
    "fast": TrainingPath(
        n_envs=FAST_N_ENVS,
        algo_kwargs=FAST_DQN_KWARGS,
        note=f"{FAST_N_ENVS} batched arenas, 4 gradient steps of 64 per {FAST_N_ENVS} "
        f"transitions (the same updates per transition, {FAST_N_ENVS}x the updates per "
        "episode)",
    ),
    "fast-4": TrainingPath(
        n_envs=4,
        algo_kwargs={**DQN_KWARGS, "train_freq": 1, "gradient_steps": 1},
        note="4 batched arenas, 1 gradient step of 64 per 4 transitions (the same updates "
        "per transition, 4x the updates per episode)",
    ),
    "fast-episode": TrainingPath(
        n_envs=FAST_N_ENVS,
        algo_kwargs={**FAST_DQN_KWARGS, EPISODE_POLICY_FLAG: True},
        note=f"{FAST_N_ENVS} batched arenas as on the fast path, each acting for a whole "
        "episode with the network of that episode's start (no policy drift within an "
        "episode)",
    ),
    "paper-episode": TrainingPath(
        n_envs=1,
        algo_kwargs={**DQN_KWARGS, EPISODE_POLICY_FLAG: True},
        note="one env as on the paper path, acting for a whole episode with the network of "
        "that episode's start (no policy drift within an episode)",
    ),
}


def _study(name: str, path: str, note: str) -> Preset:
    """The paper preset trained on another :data:`PATHS` entry."""
    return Preset(
        name=name,
        lams=PAPER_LAMS,
        seeds=(0, 1, 2, 3, 4),
        episodes=3000,
        eval_episodes=300,
        note=note,
        path=path,
    )


PRESETS: dict[str, Preset] = {
    "smoke": Preset(
        name="smoke",
        lams=(0.0, 0.8, 1.0),
        seeds=(0, 1),
        episodes=120,
        eval_episodes=20,
        note="what the test suite runs",
    ),
    "demo": Preset(
        name="demo",
        lams=(0.0, 0.5, 0.8, 1.0),
        seeds=(0, 1),
        episodes=600,
        eval_episodes=100,
        note="make demo: a few minutes",
    ),
    "quick": Preset(
        name="quick",
        lams=PAPER_LAMS,
        seeds=(0, 1, 2),
        episodes=1500,
        eval_episodes=100,
        note="all nine λ, 3 seeds",
    ),
    "paper": Preset(
        name="paper",
        lams=PAPER_LAMS,
        seeds=(0, 1, 2, 3, 4),
        episodes=3000,
        eval_episodes=300,
        note="the paper's scale",
    ),
    # the paper preset on other paths: a different result at λ >= 0.8 on the fast one
    # (BENCHMARKS.md, "The grid world's training paths")
    "paper-fast": _study("paper-fast", "fast", "the paper preset on the fast path (16 arenas)"),
    "paper-fast-4": _study("paper-fast-4", "fast-4", "the paper preset on 4 batched arenas"),
    "paper-fast-episode": _study(
        "paper-fast-episode", "fast-episode", "the fast path, each episode's network frozen"
    ),
    "paper-episode": _study(
        "paper-episode", "paper-episode", "the paper path, each episode's network frozen"
    ),
}
