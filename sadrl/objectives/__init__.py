"""Deception objectives as plug-ins: what an agent is paid for being hard to read.

One field of :class:`~sadrl.deception.DeceptionConfig`, ``objective``, picks it; its
settings are fields of the same config (so every wrapper form takes them and every one is
a flag of ``sadrl train``), and what each computed lands in ``info["sadrl"]``.

- ``sad`` (default): SAD-RL's terminal reward, equation 1 / task-timed / additive,
  weighted by λ (:mod:`sadrl.deception`); ``score_on="mode"`` fits and scores the
  per-episode surrogate on the policy's mode action at every visited state instead of the
  action taken, so sampling noise earns nothing (the wrapper then needs the policy's mode:
  ``set_mode_policy``, which ``sadrl train`` calls).
- ``ambiguity``, ``exaggeration``: a per-step payment β · f(P) from the cost-difference
  recogniser's posterior over the episode's candidate goals (:mod:`.goals`); envs with
  candidate goals only (the decoy-goal grid world).
- ``info-reg`` (Strouse et al. 2018): β · KL(π(·|s, g*) ‖ mean over the candidates g of
  π(·|s, g)) added to PPO's policy loss (:mod:`.info_reg`; the SB3 subclass is
  :class:`sadrl.training.info_reg.InfoRegPPO`). PPO only: DQN has no policy loss to add
  it to. The wrappers pay nothing per step for it.

The surrogate is fitted and scored after every episode whatever the objective, so
``info["sadrl"]["deception"]`` is always there; with λ = 0 (``reward="additive"``) it is
measured but not paid.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from sadrl.deception import DeceptionConfig
from sadrl.errors import InvalidParameterError
from sadrl.objectives.goals import (
    GOAL_OBJECTIVES,
    GoalObjective,
    ambiguity_reward,
    exaggeration_reward,
    goal_objective,
)
from sadrl.objectives.info_reg import goal_swap, info_reg_kl

__all__ = [
    "GOAL_OBJECTIVES",
    "GoalObjective",
    "ambiguity_reward",
    "check_env_objective",
    "exaggeration_reward",
    "goal_objective",
    "goal_swap",
    "info_reg_kl",
    "step_objective",
]


def step_objective(
    config: DeceptionConfig, metadata: Mapping[str, Any], params: Any, *, n_envs: int = 1
) -> GoalObjective | None:
    """The per-step payment a wrapper adds for ``config.objective`` (None for ``sad`` and
    ``info-reg``); checks that the env can serve the objective (one-line errors)."""
    check_env_objective(config, metadata, params)
    if config.objective in GOAL_OBJECTIVES:
        return goal_objective(config.objective, config.beta, metadata, params, n_envs=n_envs)
    return None


def check_env_objective(config: DeceptionConfig, metadata: Mapping[str, Any], params: Any) -> None:
    """An :class:`InvalidParameterError` where the env cannot serve ``config.objective``:
    the goal objectives need candidate goals, ``info-reg`` a declared goal swap."""
    has_goals = params is not None and bool(getattr(params, "decoys", 1))
    if config.objective in GOAL_OBJECTIVES and not (has_goals and metadata.get("sadrl_goal_state")):
        raise InvalidParameterError(
            f"objective={config.objective!r} needs an env with candidate goals (one that "
            "declares metadata['sadrl_goal_state'] and gives info['candidates'], e.g. "
            "sadrl/DecoyGridWorld-v0); this env has none"
        )
    if config.objective == "info-reg" and not (has_goals and metadata.get("sadrl_goal_swap")):
        raise InvalidParameterError(
            "objective='info-reg' needs an env with candidate goals that declares how to put "
            "another candidate in the goal's place (metadata['sadrl_goal_swap'], e.g. "
            "sadrl/DecoyGridWorld-v0); this env has none"
        )
