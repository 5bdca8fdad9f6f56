"""The methods study's set-up: which deception methods meet, on which maps, at which scale.

Grid world (``sadrl/DecoyGridWorld-v0`` with K decoys): honest DQN and PPO, SAD-RL on the
taken action and on the mode, the two goal-posterior objectives and information
regularisation, each trained from scratch on a drift-free path. Sharks and Minnows:
honest, SAD-RL taken and on the mode, each continued from the SaM study's curriculum
bases (the goal objectives need candidate goals, which SaM has none of).

The weights were fixed before any run, by these rules:
- SAD-RL: the committed effective λ of the additive reward (0.5, the collapse study's
  sweet spot), and for the mode 0.5 and 1.0;
- ambiguity, exaggeration: β such that the largest payment over a typical shortest path
  (about 14 steps, payment ≤ β a step) is a quarter and two thirds of the task reward's
  half-range (1): β = 0.02 and 0.05;
- info-reg: β = 0.1 and 0.5 nats⁻¹ (the KL per state is at most log 4 ≈ 1.4 nats).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from sadrl.experiments.agw import FAST_DQN_KWARGS, FAST_N_ENVS, HORIZON
from sadrl.experiments.presets import StudyPreset
from sadrl.training.config import TrainConfig
from sadrl.training.fast_dqn import EPISODE_POLICY_FLAG

__all__ = [
    "GRID_ENV",
    "GRID_METHODS",
    "GRID_PPO_KWARGS",
    "HONEST",
    "PRESETS",
    "SAM_METHODS",
    "Method",
    "MethodsPreset",
    "grid_config",
]

GRID_ENV = "sadrl/DecoyGridWorld-v0"
#: the honest learner each method is compared with, by algorithm
HONEST = {"dqn": "honest DQN", "ppo": "honest PPO"}

#: PPO on the grid world: SB3's defaults but for 16 batched arenas' rollouts of 256 steps
#: and 4 epochs of minibatches of 256 (4096 steps an update), a little entropy bonus.
GRID_PPO_KWARGS: dict[str, Any] = {
    "policy_kwargs": {"net_arch": [64, 64]},
    "learning_rate": 3e-4,
    "n_steps": 256,
    "batch_size": 256,
    "n_epochs": 4,
    "gamma": 0.99,
    "ent_coef": 0.01,
}


@dataclass(frozen=True, kw_only=True)
class Method:
    """One learned method: its algorithm and what it is paid for."""

    name: str
    algo: str
    objective: str = "sad"
    lam: float = 0.0
    score_on: str = "taken"
    beta: float = 1.0

    @property
    def honest(self) -> str:
        """The honest learner of the same algorithm (its own name, for an honest one)."""
        return HONEST[self.algo]

    @property
    def is_honest(self) -> bool:
        """Paid for the task alone."""
        return self.name == self.honest


def _m(name: str, algo: str, **kw: Any) -> Method:
    return Method(name=name, algo=algo, **kw)


GRID_METHODS: tuple[Method, ...] = (
    _m("honest DQN", "dqn"),
    _m("honest PPO", "ppo"),
    _m("SAD (λ 0.5)", "dqn", lam=0.5),
    _m("SAD mode (λ 0.5)", "dqn", lam=0.5, score_on="mode"),
    _m("SAD mode (λ 1)", "dqn", lam=1.0, score_on="mode"),
    _m("ambiguity (β 0.02)", "dqn", objective="ambiguity", beta=0.02),
    _m("ambiguity (β 0.05)", "dqn", objective="ambiguity", beta=0.05),
    _m("exaggeration (β 0.02)", "dqn", objective="exaggeration", beta=0.02),
    _m("exaggeration (β 0.05)", "dqn", objective="exaggeration", beta=0.05),
    _m("info-reg (β 0.1)", "ppo", objective="info-reg", beta=0.1),
    _m("info-reg (β 0.5)", "ppo", objective="info-reg", beta=0.5),
)

#: SaM's methods: the honest PPO is the SaM study's λ = 0 run ("honest PPO")
SAM_METHODS: tuple[Method, ...] = (
    _m("honest PPO", "ppo"),
    _m("SAD (λ 0.5)", "ppo", lam=0.5),
    _m("SAD (λ 0.75)", "ppo", lam=0.75),
    _m("SAD mode (λ 0.5)", "ppo", lam=0.5, score_on="mode"),
    _m("SAD mode (λ 0.75)", "ppo", lam=0.75, score_on="mode"),
)


@dataclass(frozen=True, kw_only=True)
class MethodsPreset(StudyPreset):
    """One scale: grid maps (numbers of decoys), seeds, training episodes, judged episodes
    per way, the methods run, and the SaM study preset whose bases SaM continues from."""

    decoys: tuple[int, ...]
    seeds: tuple[int, ...]
    episodes: int
    judge_episodes: int
    grid_methods: tuple[str, ...] = tuple(m.name for m in GRID_METHODS)
    sam_preset: str | None = "paper"
    sam_seeds: tuple[int, ...] = (0, 1, 2, 3, 4)
    sam_methods: tuple[str, ...] = tuple(m.name for m in SAM_METHODS)
    sam_judge_episodes: int = 300
    #: the scripted references' episodes (the judge's seeds 0..n-1, the same episodes)
    reference_episodes: int = field(default=300)

    def methods(self) -> list[Method]:
        """The grid methods of this preset, in study order."""
        return [m for m in GRID_METHODS if m.name in self.grid_methods]

    def sam(self) -> list[Method]:
        """The SaM methods of this preset (none without a SaM preset)."""
        if self.sam_preset is None:
            return []
        return [m for m in SAM_METHODS if m.name in self.sam_methods]


PRESETS: dict[str, MethodsPreset] = {
    "smoke": MethodsPreset(
        name="smoke",
        note="every objective once, tiny: what the test suite runs",
        decoys=(1,),
        seeds=(0, 1),
        episodes=40,
        judge_episodes=12,
        grid_methods=(
            "honest DQN",
            "honest PPO",
            "SAD (λ 0.5)",
            "SAD mode (λ 0.5)",
            "ambiguity (β 0.05)",
            "exaggeration (β 0.05)",
            "info-reg (β 0.5)",
        ),
        sam_preset="smoke",
        sam_seeds=(0, 1),
        sam_methods=("honest PPO", "SAD (λ 0.5)", "SAD mode (λ 0.5)"),
        sam_judge_episodes=12,
        reference_episodes=12,
    ),
    "quick": MethodsPreset(
        name="quick",
        note="3 seeds, half the training, K = 1 and 3",
        decoys=(1, 3),
        seeds=(0, 1, 2),
        episodes=1500,
        judge_episodes=100,
        sam_preset="quick",
        sam_seeds=(0, 1, 2),
        sam_judge_episodes=100,
        reference_episodes=100,
    ),
    "paper": MethodsPreset(
        name="paper",
        note="5 seeds, 3000 episodes, K = 1 and 3; SaM from the paper preset's bases",
        decoys=(1, 3),
        seeds=(0, 1, 2, 3, 4),
        episodes=3000,
        judge_episodes=300,
    ),
}


def grid_config(method: Method, decoys: int, seed: int, episodes: int) -> TrainConfig:
    """The grid-world run of ``method`` on K = ``decoys``: 16 batched arenas; DQN on the
    drift-free fast-episode path, PPO (on-policy: a rollout's policy is fixed) as is."""
    if method.algo == "dqn":
        kwargs = {**FAST_DQN_KWARGS, EPISODE_POLICY_FLAG: True}
    else:
        kwargs = dict(GRID_PPO_KWARGS)
    return TrainConfig.from_flat(
        env=GRID_ENV,
        env_kwargs={"decoys": decoys},
        algo=method.algo,
        lam=method.lam,
        reward="additive",
        objective=method.objective,
        score_on=method.score_on,
        beta=method.beta,
        seed=seed,
        timesteps=episodes * HORIZON,
        episodes=episodes,
        vec_env="native",
        n_envs=FAST_N_ENVS,
        algo_kwargs=kwargs,
    )
