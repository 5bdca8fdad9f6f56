"""Adversarial Grid World (paper section 3.4) as batched array functions (no gym).

Every function works on N arenas at once, so the single env (N = 1) and the batched
VecEnv run exactly the same code. Cells are ``(x, y)`` with ``y = 0`` the top row;
actions are 0 = up, 1 = down, 2 = left, 3 = right.

Each arena draws its random numbers from its own generator, one draw at a time in the
order the rules need them, so arena i of the VecEnv replays the single env's episodes
for the same seed and actions, whatever runs beside it. The single env draws through
:class:`~sadrl.envs.streams.Draws` (Generator calls); the VecEnv through
:class:`~sadrl.envs.streams.ArenaStreams`, the same PCG64 streams held as arrays and
drawn for all arenas at once, bit for bit the same.

The observation is built in :mod:`sadrl.envs.grid_observation` (its public names are
re-exported here), the decoy draws in :mod:`sadrl.envs.grid_decoys`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from sadrl.envs.grid_decoys import candidate_sets, draw_decoys, separable
from sadrl.envs.grid_observation import (
    _MOVES_BITS,
    DELTAS,
    GOAL_FEATURES,
    N_FEATURES,
    _bases,
    _flat,
    _ring_pattern,
    _Tables,
    _tables,
    batch_observation,
    goal_blind,
    goal_blind_columns,
)
from sadrl.envs.opponent import OPPONENT_MOVED
from sadrl.envs.streams import Draws, pick_columns
from sadrl.errors import InvalidParameterError

__all__ = [
    "DELTAS",
    "GOAL_FEATURES",
    "N_FEATURES",
    "OBSERVER_RULES",
    "START",
    "Cell",
    "GridBatch",
    "GridParams",
    "GridStep",
    "batch_observation",
    "batch_predict_action",
    "blocked_at",
    "candidate_sets",
    "goal_blind",
    "goal_blind_columns",
    "goal_candidates",
    "in_bounds",
    "reset_arenas",
    "start_observations",
    "step_arenas",
]

Cell = tuple[int, int]
START: Cell = (0, 0)
OBSERVER_RULES: tuple[str, ...] = ("predictive", "random", "surrogate")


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
    # Decoy goals (the deceptive-goal setting): each episode draws K + 1 candidates from
    # goal_candidates, pairwise at Manhattan distance >= decoy_separation, and makes one
    # of them, uniformly, the real goal; the other K are decoys, visible to all. 0: the
    # paper's env, today's episodes bit for bit.
    decoys: int = 0
    decoy_separation: int = 6

    def __post_init__(self) -> None:
        ints = {"width": 2, "height": 2, "min_goal_distance": 1, "observer_warmup": 0}
        ints |= {"observer_window": 1, "max_steps": 1, "observer_obstacles": 1}
        ints |= {"decoys": 0, "decoy_separation": 0}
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
        if self.decoys and not separable(goal_candidates(self), self.decoys, self.decoy_separation):
            raise InvalidParameterError(
                f"no {self.decoys + 1} goal candidates lie pairwise at distance >= "
                f"decoy_separation={self.decoy_separation} on this grid"
            )

    @property
    def n_features(self) -> int:
        """Observation length: the 13 features, then each decoy's x, y."""
        return N_FEATURES + 2 * self.decoys

    @classmethod
    def from_kwargs(cls, params: dict[str, Any]) -> GridParams:
        """The params from keywords; an unknown keyword is an :class:`InvalidParameterError`."""
        moved = sorted(k for k in params if k.startswith("opponent_"))
        if moved:
            raise InvalidParameterError(f"{moved}: {OPPONENT_MOVED}")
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


class GridBatch:
    """N arenas' state: navigator and goal cells (N, 2) as (x, y), the blocked map
    (N, H + 2, W + 2: the grid inside a border of walls), steps (N,), each arena's
    action history (N, max_steps) and its decoy cells (N, K, 2)."""

    def __init__(self, n: int, params: GridParams) -> None:
        self.nav = np.tile(np.array(START, dtype=np.int64), (n, 1))
        self.goal = np.zeros((n, 2), dtype=np.int64)
        self.empty = np.ones((params.height + 2, params.width + 2), dtype=bool)
        self.empty[1:-1, 1:-1] = False  # an arena's blocked map without obstacles
        self.blocked = np.tile(self.empty, (n, 1, 1))
        self.steps = np.zeros(n, dtype=np.int64)
        self.history = np.zeros((n, params.max_steps), dtype=np.int8)
        self.decoys = np.zeros((n, params.decoys, 2), dtype=np.int64)  # (N, K, 2) cells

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
    return _predict(history, np.arange(len(history)), lengths, window)


@functools.lru_cache(maxsize=16)
def _window(window: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_predict`'s constants (window, 1): each position's offset from the history's
    end and its score weight ``2**window + 2**j`` (read-only)."""
    back = np.arange(-window, 0)[:, None]
    weight = 2.0**window + 2.0 ** np.arange(window)[:, None]
    back.flags.writeable = weight.flags.writeable = False
    return back, weight


def _predict(history: np.ndarray, rows: np.ndarray, lengths: np.ndarray, window: int) -> np.ndarray:
    """:func:`batch_predict_action` for rows ``rows`` of ``history`` (no copy of them).

    Each action scores its count times 2**window plus 2**j for each position j it holds:
    counts decide, then the latest position (a higher power outweighs all lower ones),
    the same unique winner as count-then-most-recent. The scores are exact in float64
    up to a window of 47 (a longer one takes the one-hot form).
    """
    # laid out (window, k), so that each numpy loop runs along the rows
    back, weight = _window(window)
    idx = back + lengths
    valid = idx >= 0
    np.maximum(idx, 0, out=idx)
    idx += rows * history.shape[1]  # each row's flat start (a flat take is faster)
    acts = history.reshape(-1).take(idx).astype(np.int64)
    if window > 47:
        onehot = (acts[:, :, None] == np.arange(4)) & valid[:, :, None]  # (window, k, 4)
        counts = onehot.sum(axis=0)
        position = np.where(onehot, np.arange(window)[:, None, None], -1).max(axis=0)
        return np.argmax(counts * (window + 1) + position, axis=1)
    weights = valid * weight  # the position's weight where it holds an action, else 0
    acts += np.arange(0, 4 * len(rows), 4)  # each row's own 4 bins
    scores = np.bincount(acts.reshape(-1), weights.reshape(-1), minlength=4 * len(rows))
    return np.argmax(scores.reshape(len(rows), 4), axis=1)


def _free_cells(
    batch: GridBatch, rows: np.ndarray, at: np.ndarray, goals: np.ndarray | None, t: _Tables
) -> np.ndarray:
    """Which cells of the blocked maps of arenas ``rows`` are free (k, map size): no wall,
    obstacle, navigator (``at``) or avoided goal (``goals``; all flat indices). The inside
    cells keep their row-major order, so the k-th free cell is the random rule's k-th."""
    k = len(rows)
    free = ~batch.blocked[rows].reshape(k * t.size)
    mine = np.arange(0, k * t.size, t.size) - rows * t.size
    free[at + mine] = False  # ``mine`` maps an arena's flat index to its row in ``free``
    if goals is not None:
        free[goals + mine] = False
    return free.reshape(k, t.size)


#: A learning observer's model: predicted moves for (k, 13) observations.
Predictor = Callable[[np.ndarray], np.ndarray]


def _observer_cells(
    batch: GridBatch,
    rows: np.ndarray,
    at: np.ndarray,
    goals: np.ndarray | None,
    params: GridParams,
    draws: Draws,
    predictor: Predictor | None,
) -> np.ndarray:
    """Where the observer of each arena of ``rows`` puts its next obstacle, as a flat
    index into ``batch.blocked`` (-1: nowhere; ``at``: the navigators' flat cells,
    ``goals``: the goals' when the observer avoids them).

    With a ``predictor`` (a fitted learning observer) every arena blocks the move it
    predicts from the current observation. Otherwise the static rule: a random free cell
    under the ``"random"`` rule or while the history is shorter than ``observer_warmup``,
    then the block of the most common recent move. A block takes the cell the move
    enters when that is empty and not the avoided goal, else a random free neighbour (in
    action order). All the random choices of one call are drawn together (see _pick).
    """
    t = _tables(params)
    blocked = batch.blocked.reshape(-1)
    if predictor is not None:
        obs = batch_observation(batch, params, rows)
        predicted = np.asarray(predictor(obs), dtype=np.int64).reshape(len(rows))
        rand, block = np.empty(0, dtype=np.int64), np.arange(len(rows))
    else:
        steps = batch.steps[rows]
        if params.observer_rule == "random":
            rand, block = np.arange(len(rows)), np.empty(0, dtype=np.int64)
        else:
            warm = steps < params.observer_warmup
            rand, block = np.flatnonzero(warm), np.flatnonzero(~warm)
        predicted = _predict(batch.history, rows[block], steps[block], params.observer_window)
    cells = t.moves.take(predicted)  # the predicted moves' cells, for rows ``block``
    cells += at[block]
    good = ~blocked.take(cells)
    if goals is not None:
        good &= cells != goals[block]
    bad = block[~good]
    around = at[bad][:, None] + t.moves  # (k, 4): the 4 moves' cells
    free = ~blocked.take(around)
    if goals is not None:
        free &= around != goals[bad][:, None]
    out = np.empty(len(rows), dtype=np.int64)
    out[block] = cells
    if len(rand) or len(bad):
        ours = None if goals is None else goals[rand]
        (col, ok), (side, side_ok) = pick_columns(
            [(rows[rand], _free_cells(batch, rows[rand], at[rand], ours, t)), (rows[bad], free)],
            draws,
        )
        out[rand] = np.where(ok, col + rows[rand] * t.size, -1)
        out[bad] = np.where(side_ok, around[np.arange(len(bad)), side], -1)
    return out


def reset_arenas(
    batch: GridBatch,
    rows: np.ndarray,
    candidates: np.ndarray,
    draws: Draws,
    params: GridParams | None = None,
) -> np.ndarray:
    """Start new episodes in arenas ``rows``: navigator at the start, no obstacles, a goal
    drawn uniformly from ``candidates`` (:func:`goal_candidates` as an array); returns
    the drawn indices into ``candidates``. With ``params.decoys`` the goal and its decoys
    are drawn as :func:`~sadrl.envs.grid_decoys.draw_decoys` says (no further draw
    without decoys)."""
    batch.nav[rows] = START
    drawn = draws.integers(rows, np.full(len(rows), len(candidates), dtype=np.int64))
    if params is not None and params.decoys:
        drawn = draw_decoys(batch, rows, candidates, drawn, params, draws)
    batch.goal[rows] = candidates.take(drawn, axis=0)
    batch.blocked[rows] = batch.empty
    batch.steps[rows] = 0
    return drawn


@functools.lru_cache(maxsize=64)
def start_observations(params: GridParams) -> np.ndarray:
    """Each goal candidate's first observation (read-only, one row per cell of
    :func:`goal_candidates`): without decoys a fresh arena's observation depends on its
    goal only, so after :func:`reset_arenas` it is one lookup of the drawn indices.
    Only for ``decoys = 0`` (a decoy arena's first observation is computed)."""
    cells = np.array(goal_candidates(params), dtype=np.int64)
    batch = GridBatch(len(cells), params)
    batch.goal[:] = cells
    obs = batch_observation(batch, params)
    obs.flags.writeable = False
    return obs


class GridStep(NamedTuple):
    """What one step of N arenas gave: R_task (0 while running), the end flags, how
    many obstacle placements used the learning observer's model or fell back, and each
    navigator's ring byte after the step (for :func:`batch_observation`)."""

    outcome: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    model_placements: np.ndarray
    fallback_placements: np.ndarray
    ring: np.ndarray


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
    t = _tables(params)
    batch.history[np.arange(n), batch.steps] = actions
    batch.steps += 1
    blocked = batch.blocked.reshape(-1)
    base = _bases(n, t)
    at = _flat(batch.nav, base, t)
    moved = t.moves.take(actions)
    moved += at
    at = np.where(blocked.take(moved), at, moved)  # a wall or an obstacle: it stays
    batch.nav = t.cell_xy.take(at - base, axis=0)
    goals = _flat(batch.goal, base, t)
    reached = at == goals
    model = np.zeros(n, dtype=np.int64)
    fallback = np.zeros(n, dtype=np.int64)
    active = np.flatnonzero(~reached)
    placing = active[draws.uniform(active) < params.observer_p] if len(active) else active
    if len(placing):
        at_p = at[placing]
        goals_p = goals[placing] if params.observer_avoids_goal else None
        for _ in range(params.observer_obstacles):
            if learning:
                (model if predictor is not None else fallback)[placing] += 1
            cells = _observer_cells(batch, placing, at_p, goals_p, params, draws, predictor)
            blocked[cells[cells >= 0]] = True
    ring = _ring_pattern(blocked, at, t)
    walled = (ring & _MOVES_BITS) == _MOVES_BITS  # all 4 moves blocked
    walled &= ~reached
    terminated = reached | walled
    truncated = batch.steps >= params.max_steps
    truncated &= ~terminated
    outcome = reached.astype(np.float64)
    outcome -= walled | truncated
    return GridStep(outcome, terminated, truncated, model, fallback, ring)
