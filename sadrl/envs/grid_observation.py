"""The grid world's observation: its columns, its feature tables and the kernels' constants.

The observation itself is computed by the compiled kernels of
:mod:`sadrl.envs.grid_kernel` (:func:`batch_observation` calls them), from the tables
and the integer parameters built here (:func:`kernel_params`).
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
    """Per-params lookups of the observation's features, for the compiled kernels.

    Every feature is a function of one integer (a coordinate, an offset, a count, the
    step); its table holds that function evaluated by the float64 expression the rules
    state, rounded to float32, so a lookup gives the same bits as computing it.
    ``features`` holds the tables end to end and ``starts`` where each begins (x, y, dx,
    dy, distance, crowding, time, blocked flag: :mod:`sadrl.envs.grid_kernel`'s order).
    """

    def __init__(self, params: GridParams) -> None:
        w, h = params.width, params.height
        w1, h1 = w - 1, h - 1
        x = (2 * np.arange(w) / w1 - 1).astype(np.float32)  # a cell's, as the goal's
        y = (2 * np.arange(h) / h1 - 1).astype(np.float32)
        dx_t = (np.arange(-w1, w) / w1).astype(np.float32)  # index dx + w1
        dy_t = (np.arange(-h1, h) / h1).astype(np.float32)  # index dy + h1
        dist = (2 * np.arange(w1 + h1 + 1) / (w1 + h1) - 1).astype(np.float32)
        crowd = (2 * np.arange(9) / 8 - 1).astype(np.float32)  # blocked cells of the 8 around
        m = params.max_steps
        time = (2 * np.arange(m + 1) / m - 1).astype(np.float32)
        if not params.observe_time:
            time[:] = -1.0
        flag = (2.0 * np.array([False, True]) - 1).astype(np.float32)
        parts = [x, y, dx_t, dy_t, dist, crowd, time, flag]
        self.starts = np.cumsum([0] + [len(part) for part in parts[:-1]]).astype(np.int64)
        self.features = np.concatenate(parts).astype(np.float32)


@functools.lru_cache(maxsize=64)
def _tables(params: GridParams) -> _Tables:
    return _Tables(params)


@functools.lru_cache(maxsize=64)
def kernel_params(params: GridParams) -> tuple[np.ndarray, np.ndarray]:
    """The kernels' constants of ``params``: the integer vector and the feature tables
    (both read-only)."""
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
    t.features.flags.writeable = False
    return q, t.features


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
