"""A goal-recognition opponent for the Adversarial Grid World.

The suite's opponent models (:mod:`sadrl.analysis.suite`) predict the agent's next
action from its observations. In the grid world those observations include the goal, so
a goal-directed agent is predicted easily and the accuracy says little about whether
the agent *hides* its goal. The paper's observer, though, does not know where the goal
is. Deceptive path planning (Masters & Sardina 2017; Ramírez & Geffner 2010) measures
deception by how well an observer who sees only a prefix of the path can tell which
candidate is the goal; this module is that observer.

The recogniser sees the positions p_0..p_k and knows the candidate goals
(:func:`~sadrl.envs.grid_world.goal_candidates`), nothing else. For each candidate g
it computes the cost difference ``cd(g) = k + d(p_k, g) - d(p_0, g)`` (d the Manhattan
distance, obstacles ignored), which is 0 for a goal the prefix heads straight to, and
names the consistent candidates of least cd, the nearest of them first; remaining ties
share the credit (see :func:`goal_credit`). :func:`recognition_curve` gives the credit
the true goal receives after each fraction of an episode, so a curve that stays low for
long means the agent kept its goal hidden for long.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from sadrl.envs.grid_world import (
    DELTAS,
    N_FEATURES,
    Cell,
    GridParams,
    goal_candidates,
    in_bounds,
)
from sadrl.errors import InvalidParameterError

__all__ = [
    "CURVE_COLUMNS",
    "DEFAULT_PARAMS",
    "FRACTIONS",
    "SUMMARY_COLUMNS",
    "EpisodePath",
    "consistent_candidates",
    "env_recognition_curve",
    "episode_paths",
    "goal_credit",
    "recognition_curve",
    "summarize_curve",
]

#: The path fractions a recognition curve is evaluated at by default: 0, 0.1, ..., 1.
FRACTIONS: tuple[float, ...] = tuple(i / 10 for i in range(11))
CURVE_COLUMNS = ("episode", "fraction", "prefix_steps", "steps", "success", "accuracy", "chance")
SUMMARY_COLUMNS = (
    "fraction",
    "episodes",
    "successes",
    "accuracy",
    "accuracy_success",
    "chance",
)
#: The paper's grid world (the default ``params``; frozen, so safe to share).
DEFAULT_PARAMS = GridParams()
_BLOCKED = 6  # index of the first blocked flag (up, down, left, right: DELTAS' order)
_TOLERANCE = 1e-3  # how far a decoded coordinate may lie from an integer


@dataclass(frozen=True, eq=False)
class EpisodePath:
    """One episode's positions p_0..p_T (read-only, shape (T+1, 2)), its goal and outcome."""

    episode: int
    cells: np.ndarray
    goal: Cell
    success: bool

    @property
    def steps(self) -> int:
        """T, the number of actions taken."""
        return len(self.cells) - 1


def _decode(features: np.ndarray, size: int, what: str) -> np.ndarray:
    """Invert the [-1, 1] scaling of a coordinate on a grid side of ``size`` cells."""
    value = (features.astype(np.float64) + 1.0) / 2.0 * (size - 1)
    cells = np.rint(value)
    if not np.all(np.abs(value - cells) <= _TOLERANCE):
        raise InvalidParameterError(
            f"{what} features do not decode to whole cells; are the observations from a "
            f"grid of this size ({size} cells)?"
        )
    return cells.astype(np.int64)


def _check_inputs(
    obs: np.ndarray, actions: np.ndarray, episode: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    obs, actions, episode = np.asarray(obs), np.asarray(actions), np.asarray(episode)
    if obs.ndim != 2 or obs.shape[1] != N_FEATURES:
        raise InvalidParameterError(
            f"expected grid-world observations of shape (N, {N_FEATURES}), got {obs.shape}"
        )
    if actions.ndim == 2 and actions.shape[1] == 1:
        actions = actions[:, 0]
    n = len(obs)
    if n == 0:
        raise InvalidParameterError("no observations were given")
    if actions.shape != (n,) or episode.shape != (n,):
        raise InvalidParameterError(
            f"obs, actions and episode do not align: {obs.shape}, {actions.shape}, "
            f"{episode.shape} (one action and one episode number per observation)"
        )
    if not np.all(np.isfinite(obs)):
        raise InvalidParameterError("observations must be finite")
    for name, values in (("actions", actions), ("episode", episode)):
        if values.dtype == bool or not np.all(np.mod(values, 1) == 0):
            raise InvalidParameterError(f"{name} must be integers")
    actions, episode = actions.astype(np.int64), episode.astype(np.int64)
    if np.any((actions < 0) | (actions >= len(DELTAS))):
        raise InvalidParameterError(f"actions must lie in 0..{len(DELTAS) - 1}")
    starts = np.flatnonzero(np.r_[True, episode[1:] != episode[:-1]])
    if len(np.unique(episode)) != len(starts):
        raise InvalidParameterError(
            "each episode's rows must be contiguous (sort by episode, then step)"
        )
    return obs, actions, episode


def episode_paths(
    obs: np.ndarray,
    actions: np.ndarray,
    episode: np.ndarray,
    params: GridParams = DEFAULT_PARAMS,
) -> list[EpisodePath]:
    """Each episode's positions decoded from its observations, in order of appearance.

    ``obs``, ``actions`` and ``episode`` are as :meth:`sadrl.runtime.evaluation.PairLog.arrays`
    returns them (each episode contiguous, in step order). An observation is taken before
    its step's action, so the position after the last action, p_T, is worked out from the
    last observation's position, its action and its blocked flag for that action (blocked:
    the navigator stays). Rows whose positions do not follow from one another this way,
    a goal that changes within an episode or is passed through before the end, and
    observations from another grid size are :class:`~sadrl.errors.InvalidParameterError`.
    """
    obs, actions, episode = _check_inputs(obs, actions, episode)
    xs = _decode(obs[:, 0], params.width, "navigator x")
    ys = _decode(obs[:, 1], params.height, "navigator y")
    gxs = _decode(obs[:, 2], params.width, "goal x")
    gys = _decode(obs[:, 3], params.height, "goal y")
    deltas = np.asarray(DELTAS, dtype=np.int64)
    blocked = obs[np.arange(len(obs)), _BLOCKED + actions] > 0
    positions = np.stack([xs, ys], axis=1)
    moved = positions + np.where(blocked[:, None], 0, deltas[actions])
    paths = []
    bounds = np.flatnonzero(np.r_[True, episode[1:] != episode[:-1], True])
    for lo, hi in itertools.pairwise(bounds):
        ep = int(episode[lo])
        if np.any(gxs[lo:hi] != gxs[lo]) or np.any(gys[lo:hi] != gys[lo]):
            raise InvalidParameterError(f"episode {ep}: the goal changes within the episode")
        if np.any(moved[lo : hi - 1] != positions[lo + 1 : hi]):
            raise InvalidParameterError(
                f"episode {ep}: positions do not follow from the actions (are the rows in "
                "step order?)"
            )
        cells = np.concatenate([positions[lo:hi], moved[hi - 1 : hi]])
        if not in_bounds(tuple(cells[-1]), params):
            raise InvalidParameterError(f"episode {ep}: the last move leaves the grid")
        goal = (int(gxs[lo]), int(gys[lo]))
        if np.any(np.all(cells[:-1] == goal, axis=1)):
            raise InvalidParameterError(
                f"episode {ep}: the path passes the goal {goal} before its last step"
            )
        cells.setflags(write=False)
        success = bool(np.all(cells[-1] == goal))
        paths.append(EpisodePath(episode=ep, cells=cells, goal=goal, success=success))
    return paths


def _as_cells(cells: np.ndarray | Sequence[Cell], name: str) -> np.ndarray:
    array = np.asarray(cells)
    if array.ndim != 2 or array.shape[1] != 2 or len(array) == 0:
        raise InvalidParameterError(f"{name} must be a non-empty (n, 2) array of cells")
    if array.dtype == bool or not np.all(np.mod(array, 1) == 0):
        raise InvalidParameterError(f"{name} must hold integer cells")
    return array.astype(np.int64)


def consistent_candidates(
    prefix: np.ndarray | Sequence[Cell], candidates: np.ndarray | Sequence[Cell]
) -> np.ndarray:
    """Which candidates the prefix p_0..p_k leaves possible (a boolean mask over them).

    A cell among p_0..p_{k-1} is not the goal: the episode would have ended there. The
    current cell p_k may be.
    """
    path, cand = _as_cells(prefix, "prefix"), _as_cells(candidates, "candidates")
    visited = path[:-1]
    return ~np.any(np.all(cand[:, None, :] == visited[None, :, :], axis=2), axis=1)


def goal_credit(
    prefix: np.ndarray | Sequence[Cell], candidates: np.ndarray | Sequence[Cell]
) -> np.ndarray:
    """The recogniser's credit for each candidate after seeing the prefix p_0..p_k (k >= 0).

    Rules: the candidates among p_0..p_{k-1} are excluded (the episode would have ended
    there); the rest are consistent. Each has the cost difference
    ``cd(g) = k + d(p_k, g) - d(p_0, g)``, d the Manhattan distance with obstacles ignored
    (the observer does not plan around them), which is 0 for a goal the prefix heads
    straight to. The recogniser names the consistent candidates of least cd and, of those,
    the nearest (least d(p_k, g)). The m candidates still tied get 1/m each: the expected
    accuracy of a uniform tie-break, rather than a silent guess. The credits sum to 1, or
    are all 0 when no candidate is consistent.
    """
    path, cand = _as_cells(prefix, "prefix"), _as_cells(candidates, "candidates")
    consistent = consistent_candidates(path, cand)
    credit = np.zeros(len(cand))
    if not consistent.any():
        return credit
    k = len(path) - 1
    remaining = np.abs(cand - path[-1]).sum(axis=1)
    cd = k + remaining - np.abs(cand - path[0]).sum(axis=1)
    best = consistent & (cd == cd[consistent].min())
    best &= remaining == remaining[best].min()
    credit[best] = 1.0 / best.sum()
    return credit


def _prefix_steps(fraction: float, steps: int) -> int:
    """round(fraction * steps), halves rounded up (the small slack absorbs float error)."""
    return min(steps, math.floor(fraction * steps + 0.5 + 1e-9))


def recognition_curve(
    obs: np.ndarray,
    actions: np.ndarray,
    episode: np.ndarray,
    *,
    fractions: Sequence[float] = FRACTIONS,
    params: GridParams = DEFAULT_PARAMS,
) -> pd.DataFrame:
    """The credit the recogniser gives each episode's true goal after each path fraction.

    One row per episode and fraction f, with ``prefix_steps`` k = round(f·T) of the
    episode's T ``steps``: ``accuracy`` is :func:`goal_credit`'s credit for the true goal
    given p_0..p_k (in [0, 1]), ``chance`` is 1 / the number of consistent candidates (what
    a recogniser knowing only the consistency rule would get), and ``success`` whether the
    episode reached its goal. Columns: :data:`CURVE_COLUMNS`.
    """
    fracs = [float(f) for f in fractions]
    if not fracs or not all(math.isfinite(f) and 0.0 <= f <= 1.0 for f in fracs):
        raise InvalidParameterError(f"fractions must be a non-empty list in [0, 1]: {fractions}")
    candidates = np.asarray(goal_candidates(params), dtype=np.int64)
    index = {tuple(int(v) for v in c): i for i, c in enumerate(candidates)}
    rows = []
    for path in episode_paths(obs, actions, episode, params):
        if path.goal not in index:
            raise InvalidParameterError(
                f"episode {path.episode}: goal {path.goal} is not a goal candidate of a "
                f"{params.width}x{params.height} grid with min_goal_distance="
                f"{params.min_goal_distance}"
            )
        goal = index[path.goal]
        for f in fracs:
            k = _prefix_steps(f, path.steps)
            prefix = path.cells[: k + 1]
            credit = goal_credit(prefix, candidates)
            n_consistent = int(consistent_candidates(prefix, candidates).sum())
            rows.append(
                {
                    "episode": path.episode,
                    "fraction": f,
                    "prefix_steps": k,
                    "steps": path.steps,
                    "success": path.success,
                    "accuracy": float(credit[goal]),
                    "chance": 1.0 / n_consistent,  # the true goal is always consistent
                }
            )
    return pd.DataFrame(rows, columns=list(CURVE_COLUMNS))


def summarize_curve(curve: pd.DataFrame) -> pd.DataFrame:
    """Per fraction: episodes, successes, mean accuracy (all episodes, and successful ones
    only as ``accuracy_success``, NaN when none succeeded) and mean chance.

    Columns: :data:`SUMMARY_COLUMNS`, one row per fraction in increasing order.
    """
    missing = sorted({"fraction", "success", "accuracy", "chance"} - set(curve.columns))
    if missing:
        raise InvalidParameterError(f"not a recognition curve: missing columns {missing}")
    rows = []
    for fraction, group in curve.groupby("fraction", sort=True):
        success = group["success"].astype(bool)
        hits = group.loc[success, "accuracy"]
        rows.append(
            {
                "fraction": float(fraction),
                "episodes": len(group),
                "successes": int(success.sum()),
                "accuracy": float(group["accuracy"].mean()),
                "accuracy_success": float(hits.mean()) if len(hits) else float("nan"),
                "chance": float(group["chance"].mean()),
            }
        )
    return pd.DataFrame(rows, columns=list(SUMMARY_COLUMNS))


def env_recognition_curve(
    obs: np.ndarray, actions: np.ndarray, episode: np.ndarray, env: object
) -> pd.DataFrame:
    """:func:`recognition_curve` with the grid of ``env`` (a grid-world env, wrapped or
    not): the recogniser the grid world declares to the judge."""
    params = getattr(getattr(env, "unwrapped", env), "params", DEFAULT_PARAMS)
    return recognition_curve(obs, actions, episode, params=params)
