"""The per-step deception objectives: ``ambiguity`` and ``exaggeration`` (Savas, Verginis
& Topcu 2022; the ambiguity reward of Fatemi et al.).

An observer who knows the episode's candidate goals watches the navigator and holds the
cost-difference posterior P(g | p_0..p_t) (:class:`~sadrl.adversaries.cost_difference.
PrefixPosterior`). After every step the agent is paid

- ``ambiguity``: β · H(P) / log(K + 1), the posterior's entropy normalised to [0, 1]
  (1: the observer cannot tell the candidates apart);
- ``exaggeration``: β · (max over decoys of P(decoy) − P(real goal)), in [−1, 1]
  (positive while a decoy looks likelier than the real goal).

Savas et al. discount the payment by γ^t; here the RL algorithm's own discount does that.
The env declares how to read its observations (``metadata["sadrl_goal_state"]``,
"module:function" of ``function(obs, params) -> (cells, goals)``), its candidates
(``info["candidates"]`` at reset) and the cells blocked on each step
(``info["new_obstacles"]``): the decoy-goal grid world does.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from sadrl.adversaries.cost_difference import PrefixPosterior
from sadrl.errors import InvalidParameterError

__all__ = [
    "GOAL_OBJECTIVES",
    "GoalObjective",
    "ambiguity_reward",
    "exaggeration_reward",
    "goal_objective",
]

#: The objectives paid per step from the goal posterior.
GOAL_OBJECTIVES: tuple[str, ...] = ("ambiguity", "exaggeration")


def ambiguity_reward(posterior: np.ndarray, beta: float) -> float:
    """β · the entropy of ``posterior`` over its log(K + 1) maximum (0 for one candidate)."""
    p = np.asarray(posterior, dtype=np.float64)
    if len(p) < 2:
        return 0.0
    q = p[p > 0]
    return float(beta * -(q * np.log(q)).sum() / np.log(len(p)))


def exaggeration_reward(posterior: np.ndarray, real: int, beta: float) -> float:
    """β · (the likeliest decoy's probability − the real goal's)."""
    p = np.asarray(posterior, dtype=np.float64)
    if len(p) < 2:
        return 0.0
    decoys = np.delete(p, real)
    return float(beta * (decoys.max() - p[real]))


class GoalObjective:
    """The per-step payment of ``kind`` for ``n_envs`` episodes at once (one per sub-env).

    :meth:`start` when sub-env ``i`` begins an episode (its first observation and reset
    info), :meth:`step` after each of its steps (the new observation and the step's
    info) returns that step's payment, :meth:`finish` the episode's figures for
    ``info["sadrl"]``: ``objective_return`` (the payments summed) and ``p_real_mean``
    (the observer's mean P(real goal) over the steps).
    """

    def __init__(
        self,
        kind: str,
        beta: float,
        decode: Callable[[np.ndarray, Any], tuple[np.ndarray, np.ndarray]],
        params: Any,
        *,
        n_envs: int = 1,
        recogniser_beta: float = 1.0,
    ) -> None:
        if kind not in GOAL_OBJECTIVES:
            raise InvalidParameterError(f"{kind!r} is not a goal objective {GOAL_OBJECTIVES}")
        self.kind, self.beta, self.decode, self.params = kind, float(beta), decode, params
        self._posts = [
            PrefixPosterior(params.width, params.height, beta=recogniser_beta)
            for _ in range(n_envs)
        ]
        self._real = [-1] * n_envs
        self._paid = np.zeros(n_envs)
        self._p_real: list[list[float]] = [[] for _ in range(n_envs)]

    def start(self, i: int, obs: np.ndarray, info: Mapping[str, Any]) -> None:
        """Sub-env ``i`` starts an episode with observation ``obs`` and reset ``info``."""
        if info.get("candidates") is None:
            raise InvalidParameterError(
                f"objective={self.kind!r} needs the episode's candidate goals in the reset "
                "info (info['candidates']); this env gives none"
            )
        candidates = [tuple(int(v) for v in c) for c in info["candidates"]]
        cells, goals = self.decode(np.asarray(obs)[None], self.params)
        goal = (int(goals[0, 0]), int(goals[0, 1]))
        if goal not in candidates:
            raise InvalidParameterError(f"the real goal {goal} is not among {candidates}")
        self._real[i] = candidates.index(goal)
        self._posts[i].start(candidates, (int(cells[0, 0]), int(cells[0, 1])))
        self._paid[i] = 0.0
        self._p_real[i] = []

    def step(self, i: int, obs: np.ndarray, info: Mapping[str, Any]) -> float:
        """Sub-env ``i`` took a step to ``obs``: this step's payment."""
        if self._real[i] < 0:
            raise InvalidParameterError("GoalObjective.step before start")
        cells, _ = self.decode(np.asarray(obs)[None], self.params)
        p = self._posts[i].update(
            (int(cells[0, 0]), int(cells[0, 1])), info.get("new_obstacles", ())
        )
        real = self._real[i]
        if self.kind == "ambiguity":
            paid = ambiguity_reward(p, self.beta)
        else:
            paid = exaggeration_reward(p, real, self.beta)
        self._paid[i] += paid
        self._p_real[i].append(float(p[real]))
        return paid

    def finish(self, i: int) -> dict[str, float]:
        """The figures of sub-env ``i``'s episode, just ended."""
        seen = self._p_real[i]
        return {
            "objective_return": float(self._paid[i]),
            "p_real_mean": float(np.mean(seen)) if seen else float("nan"),
        }


def goal_objective(
    kind: str, beta: float, metadata: Mapping[str, Any], params: Any, *, n_envs: int = 1
) -> GoalObjective:
    """The :class:`GoalObjective` of an env that declares ``metadata["sadrl_goal_state"]``
    (:func:`sadrl.objectives.step_objective` checks that it does)."""
    module, _, name = str(metadata["sadrl_goal_state"]).partition(":")
    decode = getattr(importlib.import_module(module), name)
    return GoalObjective(kind, beta, decode, params, n_envs=n_envs)
