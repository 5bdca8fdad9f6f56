"""The decoy goals of the grid world (``GridParams(decoys=K)``), as batched array code.

Each episode draws K + 1 candidates among the goal cells, each next one uniformly among
those at Manhattan distance >= ``decoy_separation`` from all drawn so far (an arena that
runs out starts again), then the real goal's position among them uniformly: its index in
the sorted set carries no information. Draws go through the arenas' own streams, as all
of the grid world's do.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from sadrl.envs.streams import Draws, pick_columns
from sadrl.errors import InvalidParameterError

__all__ = ["candidate_distances", "candidate_sets", "draw_decoys", "separable"]

#: How many times a decoy draw that ran out of separated candidates starts again.
DECOY_ATTEMPTS = 1000


def candidate_distances(cells: Sequence[tuple[int, int]] | np.ndarray) -> np.ndarray:
    """Manhattan distances between the goal candidates (n, n)."""
    cells = np.asarray(cells, dtype=np.int64)
    return np.abs(cells[:, None, :] - cells[None, :, :]).sum(axis=2)


def separable(cells: Sequence[tuple[int, int]], decoys: int, separation: int) -> bool:
    """Whether ``decoys`` + 1 pairwise separated candidates exist (greedy from each)."""
    far = candidate_distances(cells) >= separation
    for first in range(len(far)):
        chosen, ok = [first], far[first].copy()
        while len(chosen) <= decoys and ok.any():
            nxt = int(np.flatnonzero(ok)[0])
            chosen.append(nxt)
            ok &= far[nxt]
        if len(chosen) == decoys + 1:
            return True
    return False


def draw_decoys(
    batch: Any,
    rows: np.ndarray,
    candidates: np.ndarray,
    first: np.ndarray,
    params: Any,
    draws: Draws,
) -> np.ndarray:
    """Draw each arena's K + 1 candidates (the first already drawn), then the real
    goal's position among them; the others, in draw order, become ``batch.decoys``.
    Returns the real goals' indices into ``candidates``."""
    far = candidate_distances(candidates) >= params.decoy_separation
    k = params.decoys
    picks = np.empty((len(rows), k + 1), dtype=np.int64)
    picks[:, 0] = first
    todo = np.arange(len(rows))
    for _ in range(DECOY_ATTEMPTS):
        failed = np.zeros(len(todo), dtype=bool)
        for j in range(1, k + 1):
            going = np.flatnonzero(~failed)  # an arena stops drawing at its first failure
            if not len(going):
                break
            at = todo[going]
            mask = np.logical_and.reduce(far[picks[at, :j]], axis=1)  # (m, n)
            [(col, ok)] = pick_columns([(rows[at], mask)], draws)
            picks[at, j] = col
            failed[going] = ~ok
        if not failed.any():
            break
        todo = todo[failed]  # these start again from a fresh first candidate
        picks[todo, 0] = draws.integers(
            rows[todo], np.full(len(todo), len(candidates), dtype=np.int64)
        )
    else:
        raise InvalidParameterError("could not draw separated decoys; lower decoy_separation")
    real = draws.integers(rows, np.full(len(rows), k + 1, dtype=np.int64))
    goal = picks[np.arange(len(rows)), real]
    others = picks[np.arange(k + 1)[None, :] != real[:, None]].reshape(len(rows), k)
    batch.decoys[rows] = candidates.take(others, axis=0)
    return goal


def candidate_sets(batch: Any, rows: np.ndarray | None = None) -> np.ndarray:
    """Each arena's candidates, the real goal and its decoys, sorted by (x, y) so that
    their order never tells which is real: (N, K + 1, 2)."""
    goal = batch.goal if rows is None else batch.goal[rows]
    decoys = batch.decoys if rows is None else batch.decoys[rows]
    cells = np.concatenate([goal[:, None, :], decoys], axis=1)
    order = np.lexsort((cells[:, :, 1], cells[:, :, 0]), axis=1)
    return np.take_along_axis(cells, order[:, :, None], axis=1)
