"""Adversarial Grid World (paper section 3.4) as batched functions (no gym).

Every function works on N arenas at once, so the single env (N = 1) and the batched
VecEnv run exactly the same code: the rules are the compiled kernels of
:mod:`sadrl.envs.grid_kernel`, which these functions call. Cells are ``(x, y)`` with
``y = 0`` the top row; actions are 0 = up, 1 = down, 2 = left, 3 = right.

Each arena draws its random numbers from its own generator, one draw at a time in the
order the rules need them, so arena i of the VecEnv replays the single env's episodes
for the same seed and actions, whatever runs beside it. The single env's generator is
a :class:`~sadrl.envs.streams.Draws` (numpy Generators, drawn in the kernel through
their own bit-generator functions); the VecEnv's an
:class:`~sadrl.envs.streams.ArenaStreams`, the same PCG64 streams held as arrays,
stepped in the kernel as it steps them (:mod:`sadrl.envs.jit_random`), bit for bit the
same.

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
from sadrl.envs.grid_kernel import (
    grid_finish,
    grid_move,
    grid_observe,
    grid_place,
    grid_reset,
    grid_step,
    predict_rows,
)
from sadrl.envs.grid_observation import (
    DELTAS,
    GOAL_FEATURES,
    N_FEATURES,
    batch_observation,
    goal_blind,
    goal_blind_columns,
    kernel_params,
)
from sadrl.envs.jit_random import GeneratorForm, stream_rng
from sadrl.envs.opponent import OPPONENT_MOVED
from sadrl.envs.streams import ArenaStreams, Draws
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
    action history (N, max_steps) and its decoy cells (N, K, 2).

    The navigator, goal, steps, decoys and history are views of one int64 array,
    ``cells`` (N, 5 + 2K + max_steps: nav x, y, goal x, y, steps, each decoy's x, y, then
    the actions), what the kernels of :mod:`sadrl.envs.grid_kernel` take with the
    blocked map; assigning one of them writes into it.
    """

    def __init__(self, n: int, params: GridParams) -> None:
        self._history_at = 5 + 2 * params.decoys
        self.cells = np.zeros((n, self._history_at + params.max_steps), dtype=np.int64)
        self.cells[:, 0:2] = START
        self.empty = np.ones((params.height + 2, params.width + 2), dtype=bool)
        self.empty[1:-1, 1:-1] = False  # an arena's blocked map without obstacles
        self.blocked = np.tile(self.empty, (n, 1, 1))

    @property
    def nav(self) -> np.ndarray:
        """The navigators' cells (N, 2), a writable view."""
        return self.cells[:, 0:2]

    @nav.setter
    def nav(self, value: np.ndarray) -> None:
        self.cells[:, 0:2] = value

    @property
    def goal(self) -> np.ndarray:
        """The goal cells (N, 2), a writable view."""
        return self.cells[:, 2:4]

    @goal.setter
    def goal(self, value: np.ndarray) -> None:
        self.cells[:, 2:4] = value

    @property
    def steps(self) -> np.ndarray:
        """Steps taken in each arena's episode (N,), a writable view."""
        return self.cells[:, 4]

    @steps.setter
    def steps(self, value: np.ndarray) -> None:
        self.cells[:, 4] = value

    @property
    def decoys(self) -> np.ndarray:
        """The decoy cells (N, K, 2), a writable view."""
        n = len(self.cells)
        return self.cells[:, 5 : self._history_at].reshape(n, (self._history_at - 5) // 2, 2)

    @decoys.setter
    def decoys(self, value: np.ndarray) -> None:
        self.decoys[...] = value

    @property
    def history(self) -> np.ndarray:
        """Each arena's actions (N, max_steps; the first ``steps`` of a row hold its
        episode's), a writable view."""
        return self.cells[:, self._history_at :]

    @history.setter
    def history(self, value: np.ndarray) -> None:
        self.cells[:, self._history_at :] = value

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
    actions, ties to the most recently used (rows need ``lengths >= 1``), by the
    kernel's rule (:mod:`sadrl.envs.grid_kernel`)."""
    out = np.empty(len(history), dtype=np.int64)
    predict_rows(np.ascontiguousarray(history), np.asarray(lengths, dtype=np.int64), window, out)
    return out


#: A learning observer's model: predicted moves for (k, 13) observations.
Predictor = Callable[[np.ndarray], np.ndarray]


def kernel_rng(draws: Draws | ArenaStreams) -> tuple[np.ndarray, ...]:
    """``draws`` in the form the kernels draw from (:mod:`sadrl.envs.jit_random`):
    an :class:`ArenaStreams`' arrays, or a :class:`Draws`' generators' state addresses
    (a :class:`~sadrl.envs.jit_random.GeneratorForm` kept on it, rebuilt when its
    generators change, and by a copy or an unpickling)."""
    if isinstance(draws, ArenaStreams):
        return stream_rng(draws)
    form = draws.__dict__.get("_kernel_form")
    if form is None or form.generators != draws.generators:
        form = draws._kernel_form = GeneratorForm(draws.generators)
    return form.rng


def reset_arenas(
    batch: GridBatch,
    rows: np.ndarray,
    candidates: np.ndarray,
    draws: Draws | ArenaStreams,
    params: GridParams,
    obs: np.ndarray | None = None,
) -> np.ndarray:
    """Start new episodes in arenas ``rows``: navigator at the start, no obstacles, a goal
    drawn uniformly from ``candidates`` (:func:`goal_candidates` as an array); returns
    the drawn indices into ``candidates``. With ``params.decoys`` the goal and its decoys
    are drawn as :func:`~sadrl.envs.grid_decoys.draw_decoys` says (no further draw
    without decoys). ``obs`` (flat, ``len(rows) * n_features``), without decoys: the
    arenas' first observations are written there. The kernel
    :func:`~sadrl.envs.grid_kernel.grid_reset` does all but the decoys."""
    q, ft = kernel_params(params)
    rows = np.asarray(rows, dtype=np.int64)
    drawn = np.empty(len(rows), dtype=np.int64)
    into = _NO_OBS if obs is None or params.decoys else obs
    grid_reset(batch.cells, batch.blocked, rows, kernel_rng(draws), q, ft, candidates, drawn, into)
    if params.decoys:
        drawn = draw_decoys(batch, rows, candidates, drawn, params, draws)
        batch.goal[rows] = candidates.take(drawn, axis=0)
    return drawn


_NO_OBS = np.empty(0, dtype=np.float32)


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
    many obstacle placements used the learning observer's model or fell back, and the
    arenas' new observations."""

    outcome: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    model_placements: np.ndarray
    fallback_placements: np.ndarray
    obs: np.ndarray


def step_arenas(
    batch: GridBatch,
    actions: np.ndarray,
    params: GridParams,
    draws: Draws | ArenaStreams,
    predictor: Predictor | None = None,
    learning: bool = False,
) -> GridStep:
    """Advance every arena one step, in place: move (a wall or an obstacle leaves the
    navigator where it is); unless the goal was reached, with probability ``observer_p``
    the observer places ``observer_obstacles`` obstacles one after another; then the end
    conditions (goal: +1, walled in: -1, ``max_steps``: -1, truncated).

    ``learning``: the arenas have a learning observer, which places by ``predictor`` once
    it is fitted (not None) and by the static rule before (counted as fallbacks). The
    rules are the compiled kernels of :mod:`sadrl.envs.grid_kernel`: one call without a
    ``predictor``, else the step in parts around the model's predictions.
    """
    n = len(actions)
    q, ft = kernel_params(params)
    rng = kernel_rng(draws)
    acts = np.ascontiguousarray(actions, dtype=np.int64).reshape(n)
    b, f = batch, params.n_features
    flat_out = np.zeros(n * 5, dtype=np.float64)  # per arena: outcome, end flags, placements
    out = flat_out.reshape(n, 5)
    obs = np.empty(n * f, dtype=np.float32)
    if predictor is None:
        grid_step(b.cells, b.blocked, acts, rng, q, ft, params.observer_p, learning, flat_out, obs)
    else:
        placing = np.empty(n, dtype=np.bool_)
        grid_move(b.cells, b.blocked, acts, rng, q, params.observer_p, placing)
        rows = np.flatnonzero(placing)
        if len(rows):
            seen = np.empty(len(rows) * f, dtype=np.float32)
            for _ in range(params.observer_obstacles):
                out[rows, 3] += 1.0
                grid_observe(b.cells, b.blocked, rows, q, ft, seen)
                predicted = np.asarray(predictor(seen.reshape(len(rows), f).copy()), dtype=np.int64)
                predicted = predicted.reshape(len(rows))
                if predicted.min() < 0 or predicted.max() > 3:
                    raise InvalidParameterError(f"the observer's model predicted {predicted!r}")
                grid_place(b.cells, b.blocked, rows, predicted, rng, q)
        grid_finish(b.cells, b.blocked, q, ft, flat_out, obs)
    counts = out[:, 3:].astype(np.int64)
    ended = out[:, 1] != 0.0, out[:, 2] != 0.0
    return GridStep(out[:, 0], *ended, counts[:, 0], counts[:, 1], obs.reshape(n, f))
