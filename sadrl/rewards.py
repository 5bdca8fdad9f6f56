"""The terminal rewards of SAD-RL as pure functions: equation 1, its task-timed variant
and Algorithm 1's additive form, chosen by name (:func:`terminal_reward`)."""

from __future__ import annotations

from typing import Literal

from sadrl.errors import InvalidParameterError

__all__ = [
    "REWARD_KINDS",
    "TASK_REWARDS",
    "RewardKind",
    "additive_reward",
    "paper_reward",
    "task_timed_reward",
    "terminal_reward",
]

RewardKind = Literal["paper", "additive", "task-timed"]
REWARD_KINDS: tuple[str, ...] = ("paper", "additive", "task-timed")
#: Reward kinds built on R_task and the horizon H (equation 1 and its task-timed variant).
TASK_REWARDS: frozenset[str] = frozenset({"paper", "task-timed"})


def paper_reward(
    task_outcome: float, accuracy: float, lam: float, horizon: int, length: int
) -> float:
    """Equation 1: ``[(1 - lam) * R_task + lam * (1 - 2A)] * (H - T)``.

    An episode that runs to its horizon (``T == H``) gets 0, exactly as the formula says.
    """
    return ((1.0 - lam) * task_outcome + lam * (1.0 - 2.0 * accuracy)) * (horizon - length)


def task_timed_reward(
    task_outcome: float, accuracy: float, lam: float, horizon: int, length: int
) -> float:
    """Equation 1 with the time factor on the task term only:
    ``(1 - lam) * R_task * (H - T) + lam * (1 - 2A) * H``.

    Under equation 1 an episode that runs to H scores 0 whatever its accuracy, so
    stalling hides predictability; here the deception term is paid in full whatever T.
    """
    return (1.0 - lam) * task_outcome * (horizon - length) + lam * (1.0 - 2.0 * accuracy) * horizon


def additive_reward(final_reward: float, accuracy: float, lam: float) -> float:
    """Algorithm 1, line 17: ``r_T - lam * A`` for any environment."""
    return final_reward - lam * accuracy


def terminal_reward(
    kind: str,
    *,
    task_outcome: float,
    final_reward: float,
    accuracy: float,
    lam: float,
    horizon: int | None,
    length: int,
) -> float:
    """The terminal reward of reward kind ``kind`` (one of :data:`REWARD_KINDS`)."""
    if kind == "additive":
        return additive_reward(final_reward, accuracy, lam)
    if kind not in TASK_REWARDS:
        raise InvalidParameterError(f"reward must be one of {REWARD_KINDS}, got {kind!r}")
    if horizon is None:
        raise InvalidParameterError(f"reward={kind!r} needs the horizon H")
    fn = paper_reward if kind == "paper" else task_timed_reward
    return fn(task_outcome, accuracy, lam, horizon, length)
