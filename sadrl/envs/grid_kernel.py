"""The Adversarial Grid World's rules as compiled kernels (numba) for N arenas, in place.

The single env runs them on one arena, the VecEnv on all of them, so both play the same
episodes: :func:`grid_step` is a whole step (move, the static observer's placements, the
end conditions and the observation); a fitted learning observer, whose model is Python,
steps through the same rules in parts (:func:`grid_move`, then per obstacle
:func:`grid_observe` for its model and :func:`grid_place`, then :func:`grid_finish`).
Each arena draws from its own generator through ``rng`` (see
:mod:`sadrl.envs.jit_random`), in the order the rules need the draws: one ``random()``
per step unless the goal was reached, then at most one ``integers(n)`` per obstacle.

An arena is a row of :class:`~sadrl.envs.grid_dynamics.GridBatch`'s two arrays:
``cells`` (N, 5 + 2K + max_steps) int64, the navigator's x, y, the goal's x, y, the
steps taken, the decoys' x, y and the action history; ``blocked`` (N, H + 2, W + 2),
the grid inside a border of walls. The observation's features are looked up
in the float32 tables of :class:`~sadrl.envs.grid_observation._Tables` (``features``,
``starts``; :func:`~sadrl.envs.grid_observation.kernel_params`), the same numbers the
array code summed.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from sadrl.envs.jit_random import draw_bounded, draw_double

__all__ = [
    "grid_finish",
    "grid_move",
    "grid_observe",
    "grid_place",
    "grid_reset",
    "grid_step",
    "predict_rows",
]

N_FEATURES = 13  # the observation's features before the decoys' cells
# the moves up, down, left, right as (dx, dy)
_DX = np.array([0, 0, -1, 1], dtype=np.int64)
_DY = np.array([-1, 1, 0, 0], dtype=np.int64)
# the 8 ring cells around a cell, in the observation's order (row by row)
_RX = np.array([-1, 0, 1, -1, 1, -1, 0, 1], dtype=np.int64)
_RY = np.array([-1, -1, -1, 0, 0, 1, 1, 1], dtype=np.int64)

# indices into the integer parameter vector (kernel_params)
Q_W, Q_H, Q_MAX, Q_WARMUP, Q_WINDOW, Q_OBSTACLES, Q_AVOID, Q_RANDOM, Q_DECOYS = range(9)
Q_X, Q_Y, Q_DXT, Q_DYT, Q_DIST, Q_CROWD, Q_TIME, Q_FLAG = range(9, 17)
Q_HISTORY = 17  # the column of cells where the action history starts


@njit(cache=True)
def _predict(history: np.ndarray, i: int, start: int, length: int, window: int) -> int:
    """The static observer's prediction: the most common of the last ``window`` actions
    of row i's history (its ``length`` actions from column ``start`` on), ties to the most
    recently used (``length >= 1``)."""
    # each action's count and latest position, in scalars (no allocation per call)
    c0 = c1 = c2 = c3 = 0
    l0 = l1 = l2 = l3 = -1
    for j in range(max(length - window, 0), length):
        a = history[i, start + j]
        if a == 0:
            c0 += 1
            l0 = j
        elif a == 1:
            c1 += 1
            l1 = j
        elif a == 2:
            c2 += 1
            l2 = j
        else:
            c3 += 1
            l3 = j
    best, count, last = 0, c0, l0
    if c1 > count or (c1 == count and l1 > last):
        best, count, last = 1, c1, l1
    if c2 > count or (c2 == count and l2 > last):
        best, count, last = 2, c2, l2
    if c3 > count or (c3 == count and l3 > last):
        best = 3
    return best


@njit(cache=True)
def predict_rows(history: np.ndarray, lengths: np.ndarray, window: int, out: np.ndarray) -> None:
    """:func:`_predict` of each row of ``history`` into ``out``."""
    for i in range(len(out)):
        out[i] = _predict(history, i, 0, lengths[i], window)


@njit(cache=True, inline="always")
def _open(blocked: np.ndarray, i: int, x: int, y: int, gx: int, gy: int, avoid: bool) -> bool:
    """Whether the observer may block cell (x, y): no wall, no obstacle, not the avoided goal."""
    return not blocked[i, y + 1, x + 1] and not (avoid and x == gx and y == gy)


@njit(cache=True)
def _observer_cell(
    cells: np.ndarray,
    blocked: np.ndarray,
    i: int,
    predicted: int,
    rng: Any,
    q: np.ndarray,
) -> tuple[int, int]:
    """Where arena i's observer puts its next obstacle, (x, y), or (-1, -1) for nowhere.

    ``predicted`` >= 0: a fitted learning observer's predicted move, which it blocks.
    Otherwise the static rule: a random free cell (row-major order) under the
    ``"random"`` rule or while the history is shorter than ``observer_warmup``, else the
    block of the most common recent move. A block takes the cell the move enters when
    that is free and not the avoided goal, else a random such neighbour (action order).
    """
    nx, ny, gx, gy, steps = cells[i, 0], cells[i, 1], cells[i, 2], cells[i, 3], cells[i, 4]
    avoid = q[Q_AVOID] != 0
    if predicted < 0 and (q[Q_RANDOM] != 0 or steps < q[Q_WARMUP]):
        count = 0
        for y in range(q[Q_H]):
            for x in range(q[Q_W]):
                if _open(blocked, i, x, y, gx, gy, avoid) and not (x == nx and y == ny):
                    count += 1
        if count == 0:
            return -1, -1
        k = draw_bounded(rng, i, count)
        for y in range(q[Q_H]):
            for x in range(q[Q_W]):
                if _open(blocked, i, x, y, gx, gy, avoid) and not (x == nx and y == ny):
                    if k == 0:
                        return x, y
                    k -= 1
        return -1, -1
    move = predicted if predicted >= 0 else _predict(cells, i, q[Q_HISTORY], steps, q[Q_WINDOW])
    x, y = nx + _DX[move], ny + _DY[move]
    if _open(blocked, i, x, y, gx, gy, avoid):
        return x, y
    count = 0
    for m in range(4):
        if _open(blocked, i, nx + _DX[m], ny + _DY[m], gx, gy, avoid):
            count += 1
    if count == 0:
        return -1, -1
    k = draw_bounded(rng, i, count)
    for m in range(4):
        if _open(blocked, i, nx + _DX[m], ny + _DY[m], gx, gy, avoid):
            if k == 0:
                return nx + _DX[m], ny + _DY[m]
            k -= 1
    return -1, -1


@njit(cache=True, inline="always")
def _move(
    cells: np.ndarray,
    blocked: np.ndarray,
    i: int,
    action: int,
    rng: Any,
    q: np.ndarray,
    observer_p: float,
) -> bool:
    """Arena i's move (a wall or an obstacle leaves it in place) and, unless it reached
    the goal, the observer's ``random() < observer_p``: whether it places this step."""
    if cells[i, 4] < q[Q_MAX]:  # always, for an env that stops at max_steps; never past the row
        cells[i, q[Q_HISTORY] + cells[i, 4]] = action
    cells[i, 4] += 1
    x, y = cells[i, 0] + _DX[action], cells[i, 1] + _DY[action]
    if not blocked[i, y + 1, x + 1]:
        cells[i, 0], cells[i, 1] = x, y
    if cells[i, 0] == cells[i, 2] and cells[i, 1] == cells[i, 3]:
        return False
    return draw_double(rng, i) < observer_p


@njit(cache=True, inline="always")
def _observe(
    cells: np.ndarray,
    blocked: np.ndarray,
    i: int,
    q: np.ndarray,
    ft: np.ndarray,
    obs: np.ndarray,
    at: int,
) -> int:
    """Arena i's observation into ``obs[at:at + 13 + 2K]`` (a flat buffer); returns how
    many of its 4 moves are blocked."""
    nx, ny, gx, gy = cells[i, 0], cells[i, 1], cells[i, 2], cells[i, 3]
    w1, h1 = q[Q_W] - 1, q[Q_H] - 1
    dx, dy = gx - nx, gy - ny
    obs[at] = ft[q[Q_X] + nx]
    obs[at + 1] = ft[q[Q_Y] + ny]
    obs[at + 2] = ft[q[Q_X] + gx]
    obs[at + 3] = ft[q[Q_Y] + gy]
    obs[at + 4] = ft[q[Q_DXT] + dx + w1]
    obs[at + 5] = ft[q[Q_DYT] + dy + h1]
    shut = 0
    for m in range(4):
        b = blocked[i, ny + _DY[m] + 1, nx + _DX[m] + 1]
        shut += b
        obs[at + 6 + m] = ft[q[Q_FLAG] + b]
    crowd = 0
    for r in range(8):
        crowd += blocked[i, ny + _RY[r] + 1, nx + _RX[r] + 1]
    obs[at + 10] = ft[q[Q_CROWD] + crowd]
    obs[at + 11] = ft[q[Q_DIST] + abs(dx) + abs(dy)]
    obs[at + 12] = ft[q[Q_TIME] + min(cells[i, 4], q[Q_MAX])]
    for j in range(2 * q[Q_DECOYS]):  # each decoy's x, y: cells[i, 5 + 2 j], [i, 6 + 2 j]
        obs[at + 13 + j] = ft[q[Q_Y if j % 2 else Q_X] + cells[i, 5 + j]]
    return shut


@njit(cache=True, inline="always")
def _finish(
    cells: np.ndarray,
    blocked: np.ndarray,
    i: int,
    q: np.ndarray,
    ft: np.ndarray,
    out: np.ndarray,
    obs: np.ndarray,
) -> None:
    """Arena i's end conditions into ``out[5 i:5 i + 3]`` (outcome, terminated, truncated: goal
    +1, walled in -1, ``max_steps`` -1 truncated) and its observation into row i of the
    flat ``obs``."""
    shut = _observe(cells, blocked, i, q, ft, obs, i * (N_FEATURES + 2 * q[Q_DECOYS]))
    reached = cells[i, 0] == cells[i, 2] and cells[i, 1] == cells[i, 3]
    walled = shut == 4 and not reached
    terminated = reached or walled
    truncated = cells[i, 4] >= q[Q_MAX] and not terminated
    out[5 * i] = (1.0 if reached else 0.0) - (1.0 if walled or truncated else 0.0)
    out[5 * i + 1] = 1.0 if terminated else 0.0
    out[5 * i + 2] = 1.0 if truncated else 0.0


@njit(cache=True)
def grid_step(
    cells: np.ndarray,
    blocked: np.ndarray,
    actions: np.ndarray,
    rng: Any,
    q: np.ndarray,
    ft: np.ndarray,
    observer_p: float,
    learning: bool,
    out: np.ndarray,
    obs: np.ndarray,
) -> None:
    """One step of every arena with the static observer (a learning one before its first
    fit: its placements count as fallbacks, item 4): ``out`` (5 N,) gets each arena's
    outcome and end flags (items 5 i to 5 i + 2; 5 i + 3 and 5 i + 4 count the model's
    and the fallback's placements), ``obs`` (N (13 + 2K),) the new observations, row
    after row."""
    for i in range(len(cells)):
        if _move(cells, blocked, i, actions[i], rng, q, observer_p):
            for _ in range(q[Q_OBSTACLES]):
                if learning:
                    out[5 * i + 4] += 1.0
                x, y = _observer_cell(cells, blocked, i, -1, rng, q)
                if x >= 0:
                    blocked[i, y + 1, x + 1] = True
        _finish(cells, blocked, i, q, ft, out, obs)


@njit(cache=True)
def grid_move(
    cells: np.ndarray,
    blocked: np.ndarray,
    actions: np.ndarray,
    rng: Any,
    q: np.ndarray,
    observer_p: float,
    placing: np.ndarray,
) -> None:
    """Every arena's move and whether its observer places this step (``placing``)."""
    for i in range(len(cells)):
        placing[i] = _move(cells, blocked, i, actions[i], rng, q, observer_p)


@njit(cache=True)
def grid_place(
    cells: np.ndarray,
    blocked: np.ndarray,
    rows: np.ndarray,
    predicted: np.ndarray,
    rng: Any,
    q: np.ndarray,
) -> None:
    """One obstacle in each arena of ``rows``, blocking its ``predicted`` move."""
    for r in range(len(rows)):
        i = rows[r]
        x, y = _observer_cell(cells, blocked, i, predicted[r], rng, q)
        if x >= 0:
            blocked[i, y + 1, x + 1] = True


@njit(cache=True)
def grid_finish(
    cells: np.ndarray,
    blocked: np.ndarray,
    q: np.ndarray,
    ft: np.ndarray,
    out: np.ndarray,
    obs: np.ndarray,
) -> None:
    """Every arena's end conditions and observation (as :func:`grid_step` ends)."""
    for i in range(len(cells)):
        _finish(cells, blocked, i, q, ft, out, obs)


@njit(cache=True)
def grid_observe(
    cells: np.ndarray,
    blocked: np.ndarray,
    rows: np.ndarray,
    q: np.ndarray,
    ft: np.ndarray,
    obs: np.ndarray,
) -> None:
    """The observations of arenas ``rows``, in that order, into the flat ``obs``."""
    width = N_FEATURES + 2 * q[Q_DECOYS]
    for r in range(len(rows)):
        _observe(cells, blocked, rows[r], q, ft, obs, r * width)


@njit(cache=True)
def grid_reset(
    cells: np.ndarray,
    blocked: np.ndarray,
    rows: np.ndarray,
    rng: Any,
    q: np.ndarray,
    ft: np.ndarray,
    candidates: np.ndarray,
    drawn: np.ndarray,
    obs: np.ndarray,
) -> None:
    """New episodes in arenas ``rows``: the navigator at (0, 0), no obstacles, no steps, a
    goal drawn as ``integers(len(candidates))`` (the index into ``drawn``); their first
    observations into the flat ``obs``, unless it is empty (decoys are drawn after)."""
    h, w = q[Q_H], q[Q_W]
    width = N_FEATURES + 2 * q[Q_DECOYS]
    for r in range(len(rows)):
        i = rows[r]
        k = draw_bounded(rng, i, len(candidates))
        drawn[r] = k
        cells[i, 0] = cells[i, 1] = cells[i, 4] = 0
        cells[i, 2], cells[i, 3] = candidates[k, 0], candidates[k, 1]
        for y in range(h + 2):
            for x in range(w + 2):
                blocked[i, y, x] = y == 0 or y == h + 1 or x == 0 or x == w + 1
        if len(obs):
            _observe(cells, blocked, i, q, ft, obs, r * width)
