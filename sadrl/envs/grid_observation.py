"""The grid world's observation as batched array code: its columns and its lookup tables.

The tables also hold the blocked map's flat offsets (the moves, the ring around a cell)
that the rules of :mod:`sadrl.envs.grid_dynamics` step with, so the moves live here too.
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING

import numpy as np

from sadrl.envs.grid_kernel import grid_observe
from sadrl.errors import InvalidParameterError

if TYPE_CHECKING:
    from sadrl.envs.grid_dynamics import GridBatch, GridParams

__all__ = [
    "DELTAS",
    "GOAL_FEATURES",
    "N_FEATURES",
    "batch_observation",
    "goal_blind",
    "goal_blind_columns",
]

DELTAS: tuple[tuple[int, int], ...] = ((0, -1), (0, 1), (-1, 0), (1, 0))  # up, down, left, right
N_FEATURES = 13
#: Observation indices that depend on the goal: its x, y, the offsets dx, dy, the distance.
GOAL_FEATURES: tuple[int, ...] = (2, 3, 4, 5, 11)
_D = np.array(DELTAS, dtype=np.int64)  # (4, 2) as (dx, dy)
_RING = np.array([(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)])
_NEIGHBOURS = np.concatenate([_D, _RING])  # (12, 2)
_MOVE_IN_RING = [_RING.tolist().index(list(d)) for d in DELTAS]  # each move's ring cell
_MOVES_BITS = np.uint8(sum(1 << j for j in _MOVE_IN_RING))  # a ring byte's 4 move cells


def goal_blind_columns(params: GridParams) -> tuple[int, ...]:
    """The observation columns an observer that does not know the goal sees: no goal
    feature (:data:`GOAL_FEATURES`) and no decoy cell."""
    return tuple(i for i in range(N_FEATURES) if i not in GOAL_FEATURES)


def goal_blind(observations: np.ndarray) -> np.ndarray:
    """The observations without :data:`GOAL_FEATURES`: what an observer that does not
    know the goal sees (position, blocked flags, crowding, time)."""
    obs = np.asarray(observations)
    if obs.shape[-1] < N_FEATURES or (obs.shape[-1] - N_FEATURES) % 2:
        raise InvalidParameterError(
            f"expected grid-world observations of {N_FEATURES} features (and 2 per decoy), "
            f"got shape {obs.shape}"
        )
    keep = [i for i in range(N_FEATURES) if i not in GOAL_FEATURES]
    return obs[..., keep]


class _Tables:
    """Per-params lookups for the array code: flat offsets into a blocked map and the
    observation as a sum of rows of small tables.

    Every feature is a function of one integer (a coordinate, an offset, a count, the
    step); its table holds that function evaluated by the same float64 expression as
    the rules state, rounded to float32, so a lookup gives the same bits as computing it.
    Each of the five row tables (13 columns) holds its own features and zeros elsewhere,
    so their sum is exact: no feature is -0.0, and x + 0.0 is x for any other float.
    """

    def __init__(self, params: GridParams) -> None:
        w, h = params.width, params.height
        w1, h1 = w - 1, h - 1
        self.pitch = w + 2  # a blocked map's row length
        self.size = (h + 2) * (w + 2)  # one arena's blocked map
        self.origin = self.pitch + 1  # the flat index of cell (0, 0)
        flat = _NEIGHBOURS[:, 1] * self.pitch + _NEIGHBOURS[:, 0]
        self.moves = flat[:4].copy()  # up, down, left, right
        self.ring_col = flat[4:, None].copy()  # (8, 1), the ring's offsets
        self.ring_bits = (np.uint8(1) << np.arange(8, dtype=np.uint8))[:, None]
        idx = np.arange(h * self.pitch)  # a cell's flat index from (0, 0) -> (x, y)
        self.cell_xy = np.stack([idx % self.pitch, idx // self.pitch], axis=1)
        # Feature keys: cell (x, y) is y * wide + x, an offset (dx, dy) is dy * wide + dx
        # (unique as |dx| < w), shifted by ``offset_origin`` to index its table.
        self.wide = 2 * w
        self.offset_origin = h1 * self.wide + w1
        x = (2 * np.arange(w) / w1 - 1).astype(np.float32)
        y = (2 * np.arange(h) / h1 - 1).astype(np.float32)
        self.x_norm, self.y_norm = x, y  # a cell's features, as the goal's
        xs, ys = np.arange(h * self.wide) % self.wide, np.arange(h * self.wide) // self.wide
        on = xs < w
        self.nav_rows = np.zeros((h * self.wide, N_FEATURES), dtype=np.float32)
        self.nav_rows[on, 0], self.nav_rows[on, 1] = x[xs[on]], y[ys[on]]
        self.goal_rows = np.zeros_like(self.nav_rows)
        self.goal_rows[:, 2:4] = self.nav_rows[:, 0:2]
        dx_t = (np.arange(-w1, w) / w1).astype(np.float32)  # index dx + w1
        dy_t = (np.arange(-h1, h) / h1).astype(np.float32)  # index dy + h1
        dist = (2 * np.arange(w1 + h1 + 1) / (w1 + h1) - 1).astype(np.float32)
        dxs = np.arange((2 * h - 1) * self.wide) % self.wide
        dys = np.arange((2 * h - 1) * self.wide) // self.wide
        on = dxs < 2 * w - 1
        dx, dy = dxs[on] - w1, dys[on] - h1
        self.offset_rows = np.zeros(((2 * h - 1) * self.wide, N_FEATURES), dtype=np.float32)
        self.offset_rows[on, 4], self.offset_rows[on, 5] = dx_t[dx + w1], dy_t[dy + h1]
        self.offset_rows[on, 11] = dist[np.abs(dx) + np.abs(dy)]
        flag = (2.0 * np.array([False, True]) - 1).astype(np.float32)
        crowd = (2 * np.arange(9) / 8 - 1).astype(np.float32)
        bits = (np.arange(256)[:, None] >> np.arange(8)) & 1  # (256, 8): the ring's flags
        self.ring_rows = np.zeros((256, N_FEATURES), dtype=np.float32)
        self.ring_rows[:, 6:10] = flag[bits[:, _MOVE_IN_RING]]
        self.ring_rows[:, 10] = crowd[bits.sum(axis=1)]
        m = params.max_steps
        self.time_rows = np.zeros((m + 1, N_FEATURES), dtype=np.float32)
        self.time_rows[:, 12] = (2 * np.arange(m + 1) / m - 1).astype(np.float32)
        if not params.observe_time:
            self.time_rows[:, 12] = -1.0
        # the compiled kernel's form (sadrl.envs.grid_kernel): each feature's table, end
        # to end, and each table's start
        parts = [x, y, dx_t, dy_t, dist, crowd, self.time_rows[:, 12], flag]
        self.starts = np.cumsum([0] + [len(part) for part in parts[:-1]]).astype(np.int64)
        self.features = np.concatenate(parts).astype(np.float32)


@functools.lru_cache(maxsize=64)
def _tables(params: GridParams) -> _Tables:
    return _Tables(params)


@functools.lru_cache(maxsize=64)
def kernel_params(params: GridParams) -> tuple[np.ndarray, np.ndarray]:
    """The kernels' constants of ``params``: the integer vector (read-only) and the
    feature tables."""
    t = _tables(params)
    q = np.array(
        [
            params.width,
            params.height,
            params.max_steps,
            params.observer_warmup,
            params.observer_window,
            params.observer_obstacles,
            int(params.observer_avoids_goal),
            int(params.observer_rule == "random"),
            params.decoys,
            *t.starts.tolist(),  # the order of grid_kernel's Q_* indices
            5 + 2 * params.decoys,  # where the history starts in GridBatch.cells
        ],
        dtype=np.int64,
    )
    q.flags.writeable = False
    return q, t.features


def _flat(cells: np.ndarray, base: np.ndarray, tables: _Tables) -> np.ndarray:
    """The flat index into a :class:`GridBatch` map of each cell (k, 2), ``base`` being
    its arena's flat index of (0, 0)."""
    flat = cells[:, 1] * tables.pitch
    flat += cells[:, 0]
    flat += base
    return flat


def _bases(rows: np.ndarray | int, tables: _Tables) -> np.ndarray:
    """Each arena's flat index of cell (0, 0): of arenas ``rows``, or of all ``rows``."""
    if isinstance(rows, int):
        return np.arange(tables.origin, tables.origin + rows * tables.size, tables.size)
    base = rows * tables.size
    base += tables.origin
    return base


def _ring_pattern(blocked: np.ndarray, at: np.ndarray, tables: _Tables) -> np.ndarray:
    """The 8 cells around each flat cell ``at`` of the flat blocked maps as the bits of a
    byte (bit j: ring cell j is blocked), gathered (8, n) so that each numpy loop runs
    along the arenas."""
    ring = blocked.take(tables.ring_col + at).view(np.uint8)
    ring *= tables.ring_bits
    return np.bitwise_or.reduce(ring, axis=0)


def batch_observation(
    batch: GridBatch,
    params: GridParams,
    rows: np.ndarray | None = None,
    ring: np.ndarray | None = None,
) -> np.ndarray:
    """(N, 13 + 2K) float32 features, each mapped linearly onto [-1, 1] (see the env's
    docstring; the K decoys' x, y last); only arenas ``rows``, in that order, when
    given. Computed by the compiled kernel :func:`~sadrl.envs.grid_kernel.grid_observe`;
    ``ring`` (the arenas' ring bytes, which the array code took when known) is not
    needed."""
    q, ft = kernel_params(params)
    rows = np.arange(len(batch.steps)) if rows is None else np.asarray(rows, dtype=np.int64)
    obs = np.empty(len(rows) * params.n_features, dtype=np.float32)
    grid_observe(batch.cells, batch.blocked, rows, q, ft, obs)
    return obs.reshape(len(rows), params.n_features)
