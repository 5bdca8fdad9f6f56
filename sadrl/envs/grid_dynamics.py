"""Adversarial Grid World (paper section 3.4) as batched array functions (no gym).

Every function works on N arenas at once, so the single env (N = 1) and the batched
VecEnv run exactly the same code. Cells are ``(x, y)`` with ``y = 0`` the top row;
actions are 0 = up, 1 = down, 2 = left, 3 = right.

Each arena draws its random numbers from its own generator through :class:`Draws`,
one draw at a time in the order the rules need them, so arena i of the VecEnv replays
the single env's episodes for the same seed and actions, whatever runs beside it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from sadrl.errors import InvalidParameterError

__all__ = [
    "DELTAS",
    "GOAL_FEATURES",
    "N_FEATURES",
    "OBSERVER_RULES",
    "START",
    "Cell",
    "Draws",
    "GridBatch",
    "GridParams",
    "GridStep",
    "batch_observation",
    "batch_predict_action",
    "blocked_at",
    "goal_blind",
    "goal_candidates",
    "in_bounds",
    "reset_arenas",
    "step_arenas",
]

Cell = tuple[int, int]
START: Cell = (0, 0)
DELTAS: tuple[Cell, ...] = ((0, -1), (0, 1), (-1, 0), (1, 0))  # up, down, left, right
OBSERVER_RULES: tuple[str, ...] = ("predictive", "random", "surrogate")
N_FEATURES = 13
#: Observation indices that depend on the goal: its x, y, the offsets dx, dy, the distance.
GOAL_FEATURES: tuple[int, ...] = (2, 3, 4, 5, 11)
_D = np.array(DELTAS, dtype=np.int64)  # (4, 2) as (dx, dy)
_RING = np.array([(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)])
_NEIGHBOURS = np.concatenate([_D, _RING])  # (12, 2)


def _as_int(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidParameterError(f"{name} must be an int, got {value!r}")
    if value < minimum:
        raise InvalidParameterError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


def _as_bool(name: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidParameterError(f"{name} must be a bool, got {value!r}")
    return bool(value)


@dataclass(frozen=True)
class GridParams:
    """Constants of one Adversarial Grid World; checked on construction."""

    width: int = 10
    height: int = 10
    min_goal_distance: int = 10
    observer_p: float = 0.15
    observer_rule: str = "predictive"
    observer_warmup: int = 5  # moves of history before the observer starts predicting
    observer_window: int = 8  # how many recent moves the prediction looks at
    # Observer strength: with probability observer_p after a move, it places this many
    # obstacles, one after another by its rule (the paper: p = 0.15, one obstacle).
    observer_obstacles: int = 1
    # The one thing the observer knows about the goal: it never puts an obstacle on the
    # goal cell (True, the committed set-up). False: a goal-blind observer, which may wall
    # the goal off.
    observer_avoids_goal: bool = True
    max_steps: int = 100
    # False: the step-count feature (index 12) reads -1 always, so the navigator cannot
    # tell how close the time limit is (the collapse study's "no-time" variant)
    observe_time: bool = True

    def __post_init__(self) -> None:
        ints = {"width": 2, "height": 2, "min_goal_distance": 1, "observer_warmup": 0}
        ints |= {"observer_window": 1, "max_steps": 1, "observer_obstacles": 1}
        for name, minimum in ints.items():
            object.__setattr__(self, name, _as_int(name, getattr(self, name), minimum))
        far = self.width + self.height - 2
        if self.min_goal_distance > far:
            raise InvalidParameterError(
                f"min_goal_distance={self.min_goal_distance} is unreachable: the farthest cell "
                f"of a {self.width}x{self.height} grid is {far} steps from the start"
            )
        for name in ("observe_time", "observer_avoids_goal"):
            object.__setattr__(self, name, _as_bool(name, getattr(self, name)))
        p = self.observer_p
        if isinstance(p, bool) or not isinstance(p, (int, float, np.number)):
            raise InvalidParameterError(f"observer_p must be a number, got {p!r}")
        if not (math.isfinite(p) and 0.0 <= p <= 1.0):
            raise InvalidParameterError(f"observer_p must lie in [0, 1], got {p}")
        object.__setattr__(self, "observer_p", float(p))
        if self.observer_rule not in OBSERVER_RULES:
            raise InvalidParameterError(
                f"unknown observer_rule {self.observer_rule!r}; choose from {OBSERVER_RULES}"
            )

    @classmethod
    def from_kwargs(cls, params: dict[str, Any]) -> GridParams:
        """The params from keywords; an unknown keyword is an :class:`InvalidParameterError`."""
        try:
            return cls(**params)
        except TypeError as exc:
            raise InvalidParameterError(str(exc)) from exc


def in_bounds(cell: Cell, params: GridParams) -> bool:
    """Whether ``cell`` lies on the grid."""
    return 0 <= cell[0] < params.width and 0 <= cell[1] < params.height


def goal_candidates(params: GridParams) -> list[Cell]:
    """Cells at Manhattan distance >= ``min_goal_distance`` from the start, row-major."""
    return [
        (x, y)
        for y in range(params.height)
        for x in range(params.width)
        if x + y >= params.min_goal_distance
    ]


def goal_blind(observations: np.ndarray) -> np.ndarray:
    """The observations without :data:`GOAL_FEATURES`: what an observer that does not
    know the goal sees (position, blocked flags, crowding, time)."""
    obs = np.asarray(observations)
    if obs.shape[-1] != N_FEATURES:
        raise InvalidParameterError(
            f"expected grid-world observations of {N_FEATURES} features, got shape {obs.shape}"
        )
    keep = [i for i in range(N_FEATURES) if i not in GOAL_FEATURES]
    return obs[..., keep]


class Draws:
    """Each arena's generator, drawn from exactly as ``Generator.random()`` and
    ``Generator.integers(n)`` would be, one call per arena and draw (so a single env
    holding the same generator sees the same numbers)."""

    def __init__(self, generators: Sequence[np.random.Generator]) -> None:
        self.generators = list(generators)

    def uniform(self, rows: np.ndarray) -> np.ndarray:
        """One ``random()`` per arena of ``rows``."""
        gens = self.generators
        return np.array([gens[i].random() for i in rows.tolist()], dtype=np.float64)

    def integers(self, rows: np.ndarray, highs: np.ndarray) -> np.ndarray:
        """One ``integers(high)`` per arena of ``rows`` (each high >= 1)."""
        gens = self.generators
        pairs = zip(rows.tolist(), highs.tolist(), strict=True)
        return np.array([gens[i].integers(h) for i, h in pairs], dtype=np.int64)


class GridBatch:
    """N arenas' state: navigator and goal cells (N, 2) as (x, y), the blocked map
    (N, H + 2, W + 2: the grid inside a border of walls), steps (N,) and each arena's
    action history (N, max_steps)."""

    def __init__(self, n: int, params: GridParams) -> None:
        self.nav = np.tile(np.array(START, dtype=np.int64), (n, 1))
        self.goal = np.zeros((n, 2), dtype=np.int64)
        self.blocked = np.ones((n, params.height + 2, params.width + 2), dtype=bool)
        self.blocked[:, 1:-1, 1:-1] = False
        self.steps = np.zeros(n, dtype=np.int64)
        self.history = np.zeros((n, params.max_steps), dtype=np.int8)

    @property
    def obstacles(self) -> np.ndarray:
        """The obstacles (N, H, W), a writable view of the blocked map's inside."""
        return self.blocked[:, 1:-1, 1:-1]

    @obstacles.setter
    def obstacles(self, value: np.ndarray) -> None:
        self.blocked[:, 1:-1, 1:-1] = value


def blocked_at(cells: np.ndarray, blocked: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Whether each cell (..., 2), on the grid or next to it, is a wall or holds an
    obstacle of arena ``rows`` (broadcast against the cells); ``blocked`` is a
    :class:`GridBatch` map."""
    return blocked[rows, cells[..., 1] + 1, cells[..., 0] + 1]


def batch_predict_action(history: np.ndarray, lengths: np.ndarray, window: int) -> np.ndarray:
    """The static observer's prediction per row: the most common of the last ``window``
    actions, ties to the most recently used (rows need ``lengths >= 1``)."""
    n = len(history)
    idx = lengths[:, None] - window + np.arange(window)[None, :]
    valid = idx >= 0
    acts = history[np.arange(n)[:, None], np.clip(idx, 0, None)].astype(np.int64)
    onehot = (acts[:, :, None] == np.arange(4)) & valid[:, :, None]  # (n, window, 4)
    counts = onehot.sum(axis=1)
    position = np.where(onehot, np.arange(window)[None, :, None], -1).max(axis=1)
    return np.argmax(counts * (window + 1) + position, axis=1)


def _nth_true(mask: np.ndarray, k: np.ndarray) -> np.ndarray:
    """The column of the ``k``-th True (0-based) of each row of ``mask``."""
    return np.argmax(np.cumsum(mask, axis=1) > k[:, None], axis=1)


def _pick(mask: np.ndarray, rows: np.ndarray, draws: Draws) -> tuple[np.ndarray, np.ndarray]:
    """A uniformly random True column per row of ``mask`` (k, m), drawn as
    ``cells[integers(len(cells))]`` over the row's True columns in order (no draw for a
    row with none); and whether the row had one."""
    counts = mask.sum(axis=1)
    ok = counts > 0
    col = np.zeros(len(mask), dtype=np.int64)
    if ok.any():
        k = draws.integers(rows[ok], counts[ok])
        col[ok] = _nth_true(mask[ok], k)
    return col, ok


def _block_cells(
    batch: GridBatch, rows: np.ndarray, predicted: np.ndarray, params: GridParams, draws: Draws
) -> np.ndarray:
    """The blocking cell (k, 2) for each arena's predicted move: the cell it would enter
    when that is empty and not the avoided goal, else a random free neighbour (in action
    order); -1 where there is none."""
    nav, goal = batch.nav[rows], batch.goal[rows]
    avoid = params.observer_avoids_goal
    target = nav + _D[predicted]
    good = ~blocked_at(target, batch.blocked, rows)
    if avoid:
        good &= ~(target == goal).all(axis=1)
    cells = np.where(good[:, None], target, -1)
    bad = np.flatnonzero(~good)
    if len(bad):
        r = rows[bad]
        around = nav[bad][:, None, :] + _D[None, :, :]  # (k, 4, 2)
        free = ~blocked_at(around, batch.blocked, r[:, None])
        if avoid:
            free &= ~(around == goal[bad][:, None, :]).all(axis=-1)
        col, ok = _pick(free, r, draws)
        cells[bad] = np.where(ok[:, None], around[np.arange(len(bad)), col], -1)
    return cells


def _random_cells(
    batch: GridBatch, rows: np.ndarray, params: GridParams, draws: Draws
) -> np.ndarray:
    """A uniformly random free cell (k, 2) per arena, row-major among the cells without an
    obstacle, the navigator or the avoided goal; -1 where there is none."""
    w = params.width
    free = ~batch.obstacles[rows].reshape(len(rows), -1)  # a copy (fancy indexing)
    idx = np.arange(len(rows))
    nav = batch.nav[rows]
    free[idx, nav[:, 1] * w + nav[:, 0]] = False
    if params.observer_avoids_goal:
        goal = batch.goal[rows]
        free[idx, goal[:, 1] * w + goal[:, 0]] = False
    flat, ok = _pick(free, rows, draws)
    return np.where(ok[:, None], np.stack([flat % w, flat // w], axis=1), -1)


#: A learning observer's model: predicted moves for (k, 13) observations.
Predictor = Callable[[np.ndarray], np.ndarray]


def _observer_cells(
    batch: GridBatch,
    rows: np.ndarray,
    params: GridParams,
    draws: Draws,
    predictor: Predictor | None,
) -> np.ndarray:
    """Where the observer of each arena of ``rows`` puts its next obstacle (-1: nowhere).

    With a ``predictor`` (a fitted learning observer) every arena blocks the move it
    predicts from the current observation. Otherwise the static rule: a random free cell
    under the ``"random"`` rule or while the history is shorter than ``observer_warmup``,
    then the block of the most common recent move.
    """
    if predictor is not None:
        obs = batch_observation(batch, params, rows)
        predicted = np.asarray(predictor(obs), dtype=np.int64).reshape(len(rows))
        return _block_cells(batch, rows, predicted, params, draws)
    cells = np.full((len(rows), 2), -1, dtype=np.int64)
    random_rule = np.full(len(rows), params.observer_rule == "random")
    random_rule |= batch.steps[rows] < params.observer_warmup
    if random_rule.any():
        cells[random_rule] = _random_cells(batch, rows[random_rule], params, draws)
    predictive = ~random_rule
    if predictive.any():
        r = rows[predictive]
        predicted = batch_predict_action(batch.history[r], batch.steps[r], params.observer_window)
        cells[predictive] = _block_cells(batch, r, predicted, params, draws)
    return cells


def batch_observation(
    batch: GridBatch, params: GridParams, rows: np.ndarray | None = None
) -> np.ndarray:
    """(N, 13) float32 features, each mapped linearly onto [-1, 1] (see the env's
    docstring); only arenas ``rows``, in that order, when given."""
    if rows is None:
        nav, goal, steps = batch.nav, batch.goal, batch.steps
        index = np.arange(len(steps))[:, None]
    else:
        nav, goal, steps = batch.nav[rows], batch.goal[rows], batch.steps[rows]
        index = rows[:, None]
    w1, h1 = params.width - 1, params.height - 1
    cells = nav[:, None, :] + _NEIGHBOURS[None]  # (n, 12, 2): the 4 moves, then the ring
    flags = batch.blocked[index, cells[..., 1] + 1, cells[..., 0] + 1]
    offset = goal - nav
    obs = np.empty((len(steps), N_FEATURES))
    obs[:, 0:4] = 2 * np.concatenate([nav, goal], axis=1) / np.array([w1, h1, w1, h1]) - 1
    obs[:, 4:6] = offset / np.array([w1, h1])
    obs[:, 6:10] = 2.0 * flags[:, :4] - 1
    obs[:, 10] = 2 * flags[:, 4:].sum(axis=1) / 8 - 1
    obs[:, 11] = 2 * np.abs(offset).sum(axis=1) / (w1 + h1) - 1
    if params.observe_time:
        obs[:, 12] = 2 * np.minimum(steps, params.max_steps) / params.max_steps - 1
    else:
        obs[:, 12] = -1.0
    return obs.astype(np.float32)


def reset_arenas(batch: GridBatch, rows: np.ndarray, candidates: np.ndarray, draws: Draws) -> None:
    """Start new episodes in arenas ``rows``: navigator at the start, no obstacles, a goal
    drawn uniformly from ``candidates`` (:func:`goal_candidates` as an array)."""
    batch.nav[rows] = START
    highs = np.full(len(rows), len(candidates), dtype=np.int64)
    batch.goal[rows] = candidates[draws.integers(rows, highs)]
    batch.blocked[rows, 1:-1, 1:-1] = False
    batch.steps[rows] = 0


class GridStep(NamedTuple):
    """What one step of N arenas gave: R_task (0 while running), the end flags, and how
    many obstacle placements used the learning observer's model or fell back."""

    outcome: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    model_placements: np.ndarray
    fallback_placements: np.ndarray


def step_arenas(
    batch: GridBatch,
    actions: np.ndarray,
    params: GridParams,
    draws: Draws,
    predictor: Predictor | None = None,
    learning: bool = False,
) -> GridStep:
    """Advance every arena one step, in place: move (a wall or an obstacle leaves the
    navigator where it is); unless the goal was reached, with probability ``observer_p``
    the observer places ``observer_obstacles`` obstacles one after another; then the end
    conditions (goal: +1, walled in: -1, ``max_steps``: -1, truncated).

    ``learning``: the arenas have a learning observer, which places by ``predictor`` once
    it is fitted (not None) and by the static rule before (counted as fallbacks).
    """
    n = len(actions)
    rows = np.arange(n)
    batch.history[rows, batch.steps] = actions
    batch.steps += 1
    target = batch.nav + _D[actions]
    batch.nav = np.where(blocked_at(target, batch.blocked, rows)[:, None], batch.nav, target)
    reached = (batch.nav == batch.goal).all(axis=1)
    model = np.zeros(n, dtype=np.int64)
    fallback = np.zeros(n, dtype=np.int64)
    active = np.flatnonzero(~reached)
    placing = active[draws.uniform(active) < params.observer_p] if len(active) else active
    if len(placing):
        for _ in range(params.observer_obstacles):
            if learning:
                (model if predictor is not None else fallback)[placing] += 1
            cells = _observer_cells(batch, placing, params, draws, predictor)
            put = cells[:, 0] >= 0
            batch.blocked[placing[put], cells[put, 1] + 1, cells[put, 0] + 1] = True
    around = batch.nav[:, None, :] + _D[None]
    walled = ~reached & blocked_at(around, batch.blocked, rows[:, None]).all(axis=1)
    truncated = ~reached & ~walled & (batch.steps >= params.max_steps)
    outcome = np.where(reached, 1.0, np.where(walled | truncated, -1.0, 0.0))
    return GridStep(outcome, reached | walled, truncated, model, fallback)
