"""What the decoy-goal grid world declares to the goal-based deception objectives: how to
read the navigator and the real goal off an observation, and how to put another candidate
in the real goal's place (``metadata["sadrl_goal_state"]``, ``["sadrl_goal_swap"]``)."""

from __future__ import annotations

import numpy as np

from sadrl.envs.grid_dynamics import GridBatch, GridParams
from sadrl.envs.grid_observation import GOAL_FEATURES, N_FEATURES, batch_observation

__all__ = ["decoy_cells", "grid_goal_state", "grid_goal_swap"]


def _cells(obs: np.ndarray, col: int, params: GridParams) -> np.ndarray:
    """The (N, 2) cells whose x, y features are columns ``col``, ``col + 1``."""
    x = np.rint((obs[:, col] + 1) / 2 * (params.width - 1))
    y = np.rint((obs[:, col + 1] + 1) / 2 * (params.height - 1))
    return np.stack([x, y], axis=1).astype(np.int64)


def _rows(obs: np.ndarray) -> np.ndarray:
    obs = np.asarray(obs, dtype=np.float64)
    return obs.reshape(-1, obs.shape[-1])


def grid_goal_state(obs: np.ndarray, params: GridParams) -> tuple[np.ndarray, np.ndarray]:
    """The navigator's cells and the real goals, each (N, 2), of observations (N, d)."""
    rows = _rows(obs)
    return _cells(rows, 0, params), _cells(rows, 2, params)


def decoy_cells(obs: np.ndarray, params: GridParams) -> np.ndarray:
    """The decoys' cells (N, K, 2), in the observation's order."""
    rows = _rows(obs)
    cells = [_cells(rows, N_FEATURES + 2 * j, params) for j in range(params.decoys)]
    return np.stack(cells, axis=1) if cells else np.zeros((len(rows), 0, 2), np.int64)


def grid_goal_swap(obs: np.ndarray, k: int, params: GridParams) -> np.ndarray:
    """``obs`` (N, d) as the env would show them were decoy ``k`` the real goal: the goal
    features (:data:`GOAL_FEATURES`) computed for that decoy, and decoy slot ``k``
    holding the real goal. Features that do not depend on the goal are kept."""
    rows = _rows(obs)
    if not 0 <= k < params.decoys:
        raise IndexError(f"decoy {k} of {params.decoys}")
    nav, goal = grid_goal_state(rows, params)
    decoys = decoy_cells(rows, params)
    scratch = GridBatch(len(rows), params)
    scratch.nav[:] = nav
    scratch.goal[:] = decoys[:, k]
    scratch.decoys[:] = decoys
    scratch.decoys[:, k] = goal
    fresh = batch_observation(scratch, params)
    out = np.array(obs, dtype=np.float32, copy=True).reshape(rows.shape)
    cols = [*GOAL_FEATURES, *range(N_FEATURES, params.n_features)]
    out[:, cols] = fresh[:, cols]
    return out
