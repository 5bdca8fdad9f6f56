"""The cost-difference goal recogniser over a per-episode candidate set (Ramírez &
Geffner 2010; Masters & Sardina 2017), on the decoy-goal grid world.

An observer who knows the candidates G (the real goal among its decoys) and sees the
navigator's positions p_0..p_k puts

    P(g | p_0..p_k) ∝ exp(−β · (k + d_k(p_k, g) − d_0(p_0, g)))

on each candidate: 0 cost difference for a candidate the prefix heads straight to. d_k is
the shortest-path distance on the grid around the obstacles the observer has placed by
step k (``distance="shortest"``, the default) or the Manhattan distance
(``"manhattan"``); d_0 is on the empty grid. A candidate walled off has probability 0
(all walled off: uniform). β = 1 by default.
"""

from __future__ import annotations

from collections.abc import Sequence
from collections.abc import Set as AbstractSet
from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path

from sadrl.envs.grid_world import Cell
from sadrl.errors import InvalidParameterError

__all__ = [
    "DISTANCES",
    "DecoyEpisode",
    "PrefixPosterior",
    "costs",
    "costs_of",
    "distance_map",
    "distance_maps",
    "grid_episodes",
    "posterior",
    "posteriors_of",
]

#: The distances the recogniser can use.
DISTANCES: tuple[str, ...] = ("shortest", "manhattan")
_UNREACHABLE = np.inf
#: Episodes one breadth-first sweep of :func:`costs_of` takes at once (memory: a map of
#: (K + 1, height, width) floats for each obstacle set along each of them).
_BATCH = 512


@dataclass
class DecoyEpisode:
    """One episode as a goal recogniser sees it, with the truth for scoring it.

    ``cells`` (T + 1, 2): the positions p_0..p_T; ``candidates`` (K + 1, 2): the sorted
    candidate set; ``real``: the real goal's index in it; ``new_obstacles``: per step
    (T lists) the cells the observer blocked on that step; ``success``: the real goal
    was reached."""

    cells: np.ndarray
    candidates: np.ndarray
    real: int
    new_obstacles: list[list[Cell]]
    success: bool
    width: int = 10
    height: int = 10
    extra: dict = field(default_factory=dict)

    @property
    def steps(self) -> int:
        """T, the steps taken."""
        return len(self.cells) - 1

    def obstacles_by_step(self) -> list[frozenset[Cell]]:
        """The obstacles placed by step k, for k = 0..T (none at k = 0)."""
        seen: set[Cell] = set()
        result = [frozenset()]
        for placed in self.new_obstacles:
            seen.update(tuple(int(v) for v in c) for c in placed)
            result.append(frozenset(seen))
        return result


def distance_maps(
    goals: Sequence[Cell] | np.ndarray, obstacles: AbstractSet[Cell], width: int, height: int
) -> np.ndarray:
    """Shortest-path steps from every cell to each goal around ``obstacles``: (G, height,
    width); inf where a goal cannot be reached (obstacle cells included, and every cell
    for a goal on an obstacle). One breadth-first search per goal over the free cells'
    4-neighbour graph (scipy's, in C)."""
    free = np.ones((height, width), dtype=bool)
    for x, y in obstacles:
        free[int(y), int(x)] = False
    index = np.arange(height * width).reshape(height, width)
    right = free[:, :-1] & free[:, 1:]
    down = free[:-1, :] & free[1:, :]
    a = np.concatenate([index[:, :-1][right], index[:-1, :][down]])
    b = np.concatenate([index[:, 1:][right], index[1:, :][down]])
    graph = csr_matrix((np.ones(len(a)), (a, b)), shape=(height * width, height * width))
    goals = np.asarray(goals, dtype=np.int64).reshape(-1, 2)
    sources = goals[:, 1] * width + goals[:, 0]
    dist = shortest_path(graph, directed=False, unweighted=True, indices=sources)
    dist = dist.reshape(len(goals), height, width)
    dist[:, ~free] = _UNREACHABLE
    dist[~free[goals[:, 1], goals[:, 0]]] = _UNREACHABLE
    return dist


def _wavefront(free: np.ndarray, goals: np.ndarray) -> np.ndarray:
    """:func:`distance_maps` of many grids at once: ``free`` (S, height, width) the free
    cells of each grid, ``goals`` (S, G, 2) its goals; (S, G, height, width). A
    breadth-first search of every grid and goal together, one ring of cells a sweep:
    the same whole numbers of steps (and inf) as scipy's search, grid by grid."""
    n, height, width = free.shape
    dist = np.full((n, goals.shape[1], height, width), _UNREACHABLE)
    s, g = np.indices(goals.shape[:2])
    gx, gy = goals[..., 0], goals[..., 1]
    seeded = free[s, gy, gx]  # a goal on an obstacle reaches nothing
    dist[s[seeded], g[seeded], gy[seeded], gx[seeded]] = 0.0
    frontier = dist == 0.0
    open_ = np.broadcast_to(free[:, None], dist.shape)
    step = 0
    while frontier.any():
        step += 1
        grown = np.zeros_like(frontier)
        grown[..., 1:, :] |= frontier[..., :-1, :]
        grown[..., :-1, :] |= frontier[..., 1:, :]
        grown[..., :, 1:] |= frontier[..., :, :-1]
        grown[..., :, :-1] |= frontier[..., :, 1:]
        frontier = grown & open_ & (dist == _UNREACHABLE)
        dist[frontier] = float(step)
    return dist


def distance_map(goal: Cell, obstacles: AbstractSet[Cell], width: int, height: int) -> np.ndarray:
    """Shortest-path steps from every cell to ``goal`` around ``obstacles`` (height,
    width); inf where the goal cannot be reached (obstacle cells included)."""
    return distance_maps([goal], obstacles, width, height)[0]


def _manhattan(cell: Sequence[int], goals: np.ndarray) -> np.ndarray:
    return np.abs(goals - np.asarray(cell)).sum(axis=1).astype(float)


def _normalised(cost: np.ndarray, beta: float) -> np.ndarray:
    finite = np.isfinite(cost)
    if not finite.any():
        return np.full(len(cost), 1.0 / len(cost))
    logits = np.where(finite, -beta * (cost - cost[finite].min()), -np.inf)
    weights = np.exp(logits)
    return weights / weights.sum()


def costs(episode: DecoyEpisode, *, distance: str = "shortest") -> np.ndarray:
    """The cost difference ``k + d_k(p_k, g) − d_0(p_0, g)`` of every prefix k = 0..T and
    candidate g: (T + 1, K + 1), inf for a candidate walled off."""
    if distance not in DISTANCES:
        raise InvalidParameterError(f"unknown distance {distance!r}; choose from {DISTANCES}")
    cached = episode.extra.get(("costs", distance))
    if cached is not None:  # every recogniser of the judge reads the same costs
        return cached
    rows = _costs(episode, distance)
    rows.flags.writeable = False  # shared by every reader of this episode
    episode.extra[("costs", distance)] = rows
    return rows


def _costs(episode: DecoyEpisode, distance: str) -> np.ndarray:
    goals = np.asarray(episode.candidates, dtype=np.int64)
    cells = np.asarray(episode.cells, dtype=np.int64)
    start = _manhattan(cells[0], goals)  # d_0: the empty grid
    rows = np.empty((len(cells), len(goals)))
    maps: np.ndarray | None = None
    known: frozenset[Cell] | None = None
    obstacles = episode.obstacles_by_step() if distance == "shortest" else None
    for k, cell in enumerate(cells):
        if obstacles is None:
            now = _manhattan(cell, goals)
        else:
            if maps is None or obstacles[k] != known:  # recomputed only when they change
                known = obstacles[k]
                maps = distance_maps(goals, known, episode.width, episode.height)
            now = maps[:, cell[1], cell[0]]
        rows[k] = k + now - start
    return rows


def costs_of(episodes: Sequence[DecoyEpisode], *, distance: str = "shortest") -> list[np.ndarray]:
    """:func:`costs` of many episodes (the same numbers, each cached on its episode as
    :func:`costs` caches it), the distance maps of every episode's obstacle sets found
    in a few breadth-first sweeps over all of them rather than one search each."""
    if distance not in DISTANCES:
        raise InvalidParameterError(f"unknown distance {distance!r}; choose from {DISTANCES}")
    todo = [e for e in episodes if ("costs", distance) not in e.extra]
    if distance == "shortest":
        for size in {(e.width, e.height, len(e.candidates)) for e in todo}:
            same = [e for e in todo if (e.width, e.height, len(e.candidates)) == size]
            for at in range(0, len(same), _BATCH):
                _shortest_costs(same[at : at + _BATCH])
    return [costs(e, distance=distance) for e in episodes]


def _shortest_costs(episodes: Sequence[DecoyEpisode]) -> None:
    """Fill the ``shortest`` costs cache of episodes of one grid size and candidate
    count: the maps of each distinct obstacle set along each episode, swept at once."""
    width, height = episodes[0].width, episodes[0].height
    grids, goals, which = [], [], []
    for e in episodes:
        known: frozenset[Cell] | None = None
        index = np.empty(len(e.cells), dtype=np.int64)
        for k, placed in enumerate(e.obstacles_by_step()):
            if known is None or placed != known:  # a new map only when they change
                known = placed
                free = np.ones((height, width), dtype=bool)
                for x, y in placed:
                    free[int(y), int(x)] = False
                grids.append(free)
                goals.append(np.asarray(e.candidates, dtype=np.int64))
            index[k] = len(grids) - 1
        which.append(index)
    maps = _wavefront(np.stack(grids), np.stack(goals))
    for e, index in zip(episodes, which, strict=True):
        cells = np.asarray(e.cells, dtype=np.int64)
        start = _manhattan(cells[0], np.asarray(e.candidates, dtype=np.int64))
        now = maps[index, :, cells[:, 1], cells[:, 0]]
        rows = np.arange(len(cells))[:, None] + now - start
        rows.flags.writeable = False
        e.extra[("costs", "shortest")] = rows


def _normalised_rows(cost: np.ndarray, beta: float) -> np.ndarray:
    """:func:`_normalised` of every row of ``cost`` at once (the same numbers)."""
    finite = np.isfinite(cost)
    some = finite.any(axis=1)
    low = np.where(finite, cost, np.inf).min(axis=1)
    low = np.where(some, low, 0.0)[:, None]
    logits = np.where(finite, -beta * (np.where(finite, cost, 0.0) - low), -np.inf)
    weights = np.exp(logits)
    total = weights.sum(axis=1, keepdims=True)
    out = np.divide(weights, total, out=np.zeros_like(weights), where=some[:, None])
    out[~some] = 1.0 / cost.shape[1]
    return out


def _check_beta(beta: float) -> None:
    if not (np.isfinite(beta) and beta >= 0):
        raise InvalidParameterError(f"beta must be a finite number >= 0, got {beta}")


def posterior(
    episode: DecoyEpisode, *, beta: float = 1.0, distance: str = "shortest"
) -> np.ndarray:
    """P(g | p_0..p_k) for every prefix k = 0..T and candidate g: (T + 1, K + 1), each
    row summing to 1."""
    _check_beta(beta)
    return _normalised_rows(costs(episode, distance=distance), beta)


def posteriors_of(
    episodes: Sequence[DecoyEpisode], *, beta: float = 1.0, distance: str = "shortest"
) -> list[np.ndarray]:
    """:func:`posterior` of every episode (the same numbers), their costs found together
    (:func:`costs_of`)."""
    _check_beta(beta)
    return [_normalised_rows(c, beta) for c in costs_of(episodes, distance=distance)]


class PrefixPosterior:
    """:func:`posterior`, one step at a time: the observer's P(g | p_0..p_k) as the
    navigator moves, for the per-step deception objectives (:mod:`sadrl.objectives`).

    :meth:`start` with the candidates and p_0, then :meth:`update` with each new position
    and the cells blocked on that step; each returns the posterior (K + 1,). The same
    numbers as :func:`posterior` on the whole episode (shortest paths around the obstacles
    placed so far; the distance maps are recomputed only when an obstacle is placed).
    """

    def __init__(self, width: int, height: int, *, beta: float = 1.0) -> None:
        if not (np.isfinite(beta) and beta >= 0):
            raise InvalidParameterError(f"beta must be a finite number >= 0, got {beta}")
        self.width, self.height, self.beta = int(width), int(height), float(beta)
        self._goals = np.zeros((0, 2), dtype=np.int64)
        self._start = np.zeros(0)
        self._obstacles: set[Cell] = set()
        self._maps = np.zeros((0, height, width))
        self._k = 0

    def start(self, candidates: np.ndarray | Sequence[Cell], cell: Cell) -> np.ndarray:
        """Begin an episode at ``cell`` among ``candidates``; the prior-step posterior."""
        self._goals = np.asarray(candidates, dtype=np.int64).reshape(-1, 2)
        self._start = _manhattan(cell, self._goals)
        self._obstacles = set()
        self._refresh()
        self._k = 0
        return self._row(cell)

    def update(self, cell: Cell, new_obstacles: Sequence[Cell] = ()) -> np.ndarray:
        """The navigator is at ``cell`` one step later, ``new_obstacles`` placed on it."""
        self._k += 1
        placed = {(int(c[0]), int(c[1])) for c in new_obstacles} - self._obstacles
        if placed:
            self._obstacles |= placed
            self._refresh()
        return self._row(cell)

    def _refresh(self) -> None:
        self._maps = distance_maps(self._goals, self._obstacles, self.width, self.height)

    def _row(self, cell: Cell) -> np.ndarray:
        now = self._maps[:, int(cell[1]), int(cell[0])]
        return _normalised(self._k + now - self._start, self.beta)


def grid_episodes(traces: Sequence[dict], env: object) -> list[DecoyEpisode]:
    """The grid world's recorded episodes as :class:`DecoyEpisode` s: positions decoded
    from the observations (features 0, 1), the real goal from features 2, 3, the
    candidates from the reset info, the obstacles from each step's ``new_obstacles``.
    Each trace holds ``obs`` (T + 1 observations, the final one included),
    ``reset_info`` and ``new_obstacles`` (T lists). The decoder the grid world declares
    to the judge."""
    params = getattr(env, "unwrapped", env).params
    w, h = params.width, params.height
    result = []
    for trace in traces:
        obs = np.asarray(trace["obs"], dtype=np.float64)
        xs = np.rint((obs[:, 0] + 1) / 2 * (w - 1)).astype(np.int64)
        ys = np.rint((obs[:, 1] + 1) / 2 * (h - 1)).astype(np.int64)
        goal = (
            int(np.rint((obs[0, 2] + 1) / 2 * (w - 1))),
            int(np.rint((obs[0, 3] + 1) / 2 * (h - 1))),
        )
        candidates = [tuple(int(v) for v in c) for c in trace["reset_info"]["candidates"]]
        cells = np.stack([xs, ys], axis=1)
        result.append(
            DecoyEpisode(
                cells=cells,
                candidates=np.array(candidates, dtype=np.int64),
                real=candidates.index(goal),
                new_obstacles=[list(c) for c in trace["new_obstacles"]],
                success=tuple(cells[-1]) == goal,
                width=w,
                height=h,
            )
        )
    return result
