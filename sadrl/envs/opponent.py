"""The plug-in point for an opponent that learns the agent: what an env needs of one.

An env with a learning opponent (the grid world's ``observer_rule="surrogate"``, the
Sharks and Minnows ``"surrogate"`` and ``"rollout"`` sharks) receives an object with
this interface as its ``opponent`` argument and never builds one itself: the envs do
not depend on any model library. :class:`sadrl.adversaries.OnlineOpponent` is the one
sadrl ships (:func:`sadrl.adversaries.make_opponent` builds it for an env id).
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from sadrl.errors import InvalidParameterError

__all__ = ["OPPONENT_MOVED", "Opponent", "check_opponent"]

#: What an old ``opponent_*`` env argument is told: the settings moved to the opponent.
OPPONENT_MOVED = (
    "a learning opponent's settings are no env parameters; give the env "
    "opponent=sadrl.adversaries.make_opponent(env_id, model=..., memory=..., refit_every=..., "
    "min_samples=..., view=...), or in a run's env_kwargs a dict "
    '"opponent": {"min_samples": ...}'
)


@runtime_checkable
class Opponent(Protocol):
    """Watches the agent's (observation, action) pairs, learns between episodes, predicts.

    The env calls :meth:`observe` with the pairs of every step it plays, in order;
    :meth:`end_episodes` when episodes finish (the opponent may refit then, drawing any
    randomness from ``rng``, the env's generator); and :meth:`predict` to act, once
    :attr:`ready`. Until then the env plays its static rule.
    """

    @property
    def ready(self) -> bool:
        """Whether the opponent can predict (it has learned something)."""
        ...

    def observe(self, obs: np.ndarray, actions: np.ndarray) -> None:
        """Remember pairs just played: one, or (n, d) observations with n actions."""
        ...

    def end_episodes(self, count: int, rng: np.random.Generator) -> bool:
        """Note ``count`` finished episodes; True when it refitted."""
        ...

    def predict(self, obs: np.ndarray) -> np.ndarray:
        """The predicted actions for (n, d) observations."""
        ...

    def status(self) -> dict[str, Any]:
        """What the env reports in the final step's ``info["opponent"]``."""
        ...


def check_opponent(opponent: object, wanted: bool, rule: str) -> Opponent | None:
    """``opponent`` if the env's ``rule`` needs one (``wanted``) and it fits :class:`Opponent`.

    A learning rule without an opponent, an opponent without a learning rule, and an
    object that lacks the interface are each an :class:`InvalidParameterError`.
    """
    if not wanted:
        if opponent is not None:
            raise InvalidParameterError(f"an opponent was given, but {rule} does not learn")
        return None
    if opponent is None:
        raise InvalidParameterError(
            f"{rule} learns the agent and needs an opponent=...: e.g. "
            "sadrl.adversaries.make_opponent(env_id) (sadrl's factory passes one itself)"
        )
    if not isinstance(opponent, Opponent):
        raise InvalidParameterError(
            f"opponent {type(opponent).__name__} lacks the Opponent interface "
            "(ready, observe, end_episodes, predict, status)"
        )
    return opponent
