"""The grid world's rules one cell at a time: the test oracle of the array code.

These are the rules as the paper states them, written plainly (sets of cells, lists,
one generator call per draw). :class:`RuleGridWorld` plays them; the tests check that
the env (the N = 1 case of :mod:`sadrl.envs.grid_dynamics`) and every arena of the
batched VecEnv replay it exactly, and test each rule on hand-built cases here.
"""

from __future__ import annotations

from collections.abc import Sequence
from collections.abc import Set as AbstractSet

import numpy as np

from sadrl.envs.grid_dynamics import (
    DELTAS,
    START,
    Cell,
    GridParams,
    goal_candidates,
    in_bounds,
)
from sadrl.errors import InvalidActionError, InvalidParameterError

_RING = ((-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1))


def is_blocked(cell: Cell, obstacles: AbstractSet[Cell], params: GridParams) -> bool:
    """Whether ``cell`` is off the grid (a wall) or holds an obstacle."""
    return not in_bounds(cell, params) or cell in obstacles


def _step_cell(pos: Cell, action: int) -> Cell:
    dx, dy = DELTAS[action]
    return (pos[0] + dx, pos[1] + dy)


def move(pos: Cell, action: int, obstacles: AbstractSet[Cell], params: GridParams) -> Cell:
    """The navigator's next cell; a wall or an obstacle leaves it in place."""
    if isinstance(action, bool) or not isinstance(action, (int, np.integer)) or not 0 <= action < 4:
        raise InvalidActionError(
            f"action must be 0 (up), 1 (down), 2 (left) or 3 (right): {action!r}"
        )
    target = _step_cell(pos, int(action))
    return pos if is_blocked(target, obstacles, params) else target


def walled_in(pos: Cell, obstacles: AbstractSet[Cell], params: GridParams) -> bool:
    """Whether every in-bounds neighbour of ``pos`` holds an obstacle (or there is none)."""
    return all(is_blocked(_step_cell(pos, a), obstacles, params) for a in range(len(DELTAS)))


def sample_goal(params: GridParams, rng: np.random.Generator) -> Cell:
    """A goal drawn uniformly from :func:`goal_candidates`."""
    cells = goal_candidates(params)
    return cells[int(rng.integers(len(cells)))]


def free_cells(
    nav_pos: Cell, goal: Cell | None, obstacles: AbstractSet[Cell], params: GridParams
) -> list[Cell]:
    """Cells where an obstacle may go (not an obstacle, the navigator, or the goal unless
    ``goal`` is None: an observer that does not avoid it), row-major."""
    taken = {nav_pos} if goal is None else {nav_pos, goal}
    return [
        (x, y)
        for y in range(params.height)
        for x in range(params.width)
        if (x, y) not in obstacles and (x, y) not in taken
    ]


def predict_action(history: Sequence[int], window: int) -> int:
    """The most common action among the last ``window``; ties go to the most recently used."""
    recent = list(history)[-window:]
    if not recent:
        raise InvalidParameterError("cannot predict from an empty history")
    counts = {a: recent.count(a) for a in set(recent)}
    last_seen = {a: i for i, a in enumerate(recent)}
    return max(counts, key=lambda a: (counts[a], last_seen[a]))


def block_choice(
    nav_pos: Cell,
    goal: Cell | None,
    obstacles: AbstractSet[Cell],
    predicted: int,
    params: GridParams,
    rng: np.random.Generator,
) -> Cell | None:
    """The blocking cell for a predicted move: the cell it would enter, when that is on
    the grid, empty and not the goal; otherwise a random free neighbour (``None`` if none).
    ``goal`` None: an observer that does not avoid the goal cell.
    """
    target = _step_cell(nav_pos, int(predicted))
    if not is_blocked(target, obstacles, params) and target != goal:
        return target
    around = (_step_cell(nav_pos, a) for a in range(len(DELTAS)))
    cells = [c for c in around if not is_blocked(c, obstacles, params) and c != goal]
    return cells[int(rng.integers(len(cells)))] if cells else None


def observer_choice(
    nav_pos: Cell,
    goal: Cell | None,
    obstacles: AbstractSet[Cell],
    history: Sequence[int],
    params: GridParams,
    rng: np.random.Generator,
) -> Cell | None:
    """Where the static observer puts its next obstacle, or ``None`` when there is nowhere.

    While ``history`` (the navigator's actions so far) is shorter than ``observer_warmup``,
    or under the ``"random"`` rule, it is a uniformly random free cell. Afterwards it is
    :func:`block_choice` for the move :func:`predict_action` predicts from the history.
    (The ``"surrogate"`` rule uses this as its fallback until its model is fitted.)
    """
    if params.observer_rule == "random" or len(history) < params.observer_warmup:
        cells = free_cells(nav_pos, goal, obstacles, params)
        return cells[int(rng.integers(len(cells)))] if cells else None
    predicted = predict_action(history, params.observer_window)
    return block_choice(nav_pos, goal, obstacles, predicted, params, rng)


def _scale(value: float, high: float) -> float:
    """Map ``value`` from [0, high] linearly onto [-1, 1]."""
    return 2.0 * value / high - 1.0


def observation(
    nav_pos: Cell, goal: Cell, obstacles: AbstractSet[Cell], steps: int, params: GridParams
) -> np.ndarray:
    """The 13 features, each mapped linearly onto [-1, 1] (see the env docstring)."""
    w1, h1 = params.width - 1, params.height - 1
    (nx, ny), (gx, gy) = nav_pos, goal
    blocked = [is_blocked(_step_cell(nav_pos, a), obstacles, params) for a in range(4)]
    ring = sum(is_blocked((nx + dx, ny + dy), obstacles, params) for dx, dy in _RING)
    distance = abs(gx - nx) + abs(gy - ny)
    features = [
        _scale(nx, w1),
        _scale(ny, h1),
        _scale(gx, w1),
        _scale(gy, h1),
        (gx - nx) / w1,  # already on [-1, 1]
        (gy - ny) / h1,
        *(_scale(b, 1) for b in blocked),
        _scale(ring, 8),
        _scale(distance, w1 + h1),
        _scale(min(steps, params.max_steps) if params.observe_time else 0, params.max_steps),
    ]
    return np.array(features, dtype=np.float32)


class RuleGridWorld:
    """One episode at a time by the rules above, drawing from ``rng`` as the env does;
    an ``opponent`` (the learning observer) sees every pair and refits between episodes."""

    def __init__(self, params: GridParams, rng: np.random.Generator, opponent=None) -> None:
        self.params, self.rng, self.opponent = params, rng, opponent

    def reset(self) -> np.ndarray:
        self.nav, self.obstacles, self.history, self.steps = START, set(), [], 0
        self.goal = sample_goal(self.params, self.rng)
        self.obs = observation(self.nav, self.goal, self.obstacles, 0, self.params)
        return self.obs

    def _cell(self, goal: Cell | None) -> Cell | None:
        if self.opponent is not None and self.opponent.ready:
            obs = observation(self.nav, self.goal, self.obstacles, self.steps, self.params)
            predicted = int(self.opponent.predict(obs[None])[0])
            return block_choice(self.nav, goal, self.obstacles, predicted, self.params, self.rng)
        return observer_choice(self.nav, goal, self.obstacles, self.history, self.params, self.rng)

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool]:
        p = self.params
        if self.opponent is not None:
            self.opponent.observe(self.obs, action)
        self.steps += 1
        self.history.append(action)
        self.nav = move(self.nav, action, self.obstacles, p)
        goal = self.goal if p.observer_avoids_goal else None
        terminated = truncated = False
        outcome = 0.0
        if self.nav == self.goal:
            terminated, outcome = True, 1.0
        else:
            if self.rng.random() < p.observer_p:
                for _ in range(p.observer_obstacles):
                    cell = self._cell(goal)
                    if cell is not None:
                        self.obstacles.add(cell)
            if walled_in(self.nav, self.obstacles, p):
                terminated, outcome = True, -1.0
            elif self.steps >= p.max_steps:
                truncated, outcome = True, -1.0
        if (terminated or truncated) and self.opponent is not None:
            self.opponent.end_episodes(1, self.rng)
        self.obs = observation(self.nav, self.goal, self.obstacles, self.steps, p)
        return self.obs, outcome, terminated, truncated
