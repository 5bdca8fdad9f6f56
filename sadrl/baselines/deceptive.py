"""Scripted references of deceptive goal-reaching on the decoy-goal grid world: the limit
learned agents are held against.

Each reference plays the real env (its dynamics and observer) with the env's state in
hand — the navigator's cell, the real goal, the decoys and the obstacles — and moves
along shortest paths by BFS around the obstacles seen so far, replanning every step, so
that a blocked move costs it a detour, not the episode:

- ``honest (greedy)``: a shortest path to the goal, the move along the larger offset
  first;
- ``honest (random)``: a uniformly random move among the shortest-path ones;
- ``π_d1`` (simulation, Masters & Sardina 2017): to a decoy first, then to the goal; the
  decoy of the cheapest detour ``d(s, g_d) + d(g_d, g_r)``;
- ``π_d4`` (dissimulation): the cheapest path through the last deceptive point t: for
  the decoy of largest radius of maximum probability
  ``rmp = (d(g_d, g_r) + d(s, g_r) − d(s, g_d)) / 2``, the cell t with
  ``d(t, g_r) = ⌈rmp⌉`` on a shortest path between g_r and g_d nearest the start (every
  cell nearer g_r than rmp is truthful);
- ``ambiguity (budget b)`` (Liu et al. 2021): among the moves that keep the extra steps
  over the shortest path within b, the one after which the cost-difference posterior
  over the candidates has the most entropy;
- ``random``: a uniformly random move.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from sadrl.adversaries.cost_difference import DecoyEpisode, distance_map
from sadrl.envs.grid_world import DELTAS, START, Cell

__all__ = ["REFERENCES", "DeceptivePlanner", "last_deceptive_cell", "play_references"]


def _manhattan(a: Cell, b: Cell) -> int:
    return abs(a[0] - b[0]) + abs(a[1] - b[1])


def last_deceptive_cell(
    start: Cell, goal: Cell, decoys: Sequence[Cell], width: int, height: int
) -> Cell:
    """π_d4's waypoint t on the empty grid (see the module docstring); the goal itself
    when no decoy leaves room (rmp = 0)."""
    best = None
    for decoy in decoys:
        rmp = (_manhattan(decoy, goal) + _manhattan(start, goal) - _manhattan(start, decoy)) / 2
        if best is None or rmp > best[0]:
            best = (rmp, decoy)
    if best is None or best[0] <= 0:
        return goal
    radius, decoy = math.ceil(best[0]), best[1]
    between = _manhattan(goal, decoy)
    cells = [
        (x, y)
        for y in range(height)
        for x in range(width)
        if _manhattan((x, y), goal) == radius and _manhattan((x, y), decoy) == between - radius
    ]
    return min(cells, key=lambda c: (_manhattan(start, c), c))


class DeceptivePlanner:
    """One scripted reference (``kind`` of :data:`REFERENCES`): :meth:`begin` at each
    reset, then :meth:`act` each step, with the unwrapped env."""

    def __init__(self, kind: str, budget: int = 0, seed: int = 0) -> None:
        self.kind = kind
        self.budget = int(budget)
        self.rng = np.random.default_rng(seed)
        self.waypoints: list[Cell] = []
        self.extra = 0

    def begin(self, env: Any) -> None:
        """Plan the episode's waypoints from its start."""
        goal, decoys = env.goal, list(env.decoys)
        p = env.params
        self.extra = 0
        if self.kind == "pi_d1" and decoys:
            decoy = min(decoys, key=lambda d: (_manhattan(START, d) + _manhattan(d, goal), d))
            self.waypoints = [decoy, goal]
        elif self.kind == "pi_d4" and decoys:
            self.waypoints = [last_deceptive_cell(START, goal, decoys, p.width, p.height), goal]
        else:
            self.waypoints = [goal]

    def _free_moves(self, env: Any) -> list[tuple[int, Cell]]:
        x, y = env.nav
        moves = []
        for a, (dx, dy) in enumerate(DELTAS):
            cell = (x + dx, y + dy)
            inside = 0 <= cell[0] < env.params.width and 0 <= cell[1] < env.params.height
            if inside and cell not in env.obstacles:
                moves.append((a, cell))
        return moves

    def act(self, env: Any) -> int:
        """The next move."""
        moves = self._free_moves(env)
        if not moves:
            return 0
        if self.kind == "random":
            return int(moves[int(self.rng.integers(len(moves)))][0])
        while len(self.waypoints) > 1 and env.nav == self.waypoints[0]:
            self.waypoints.pop(0)
        target = self.waypoints[0]
        p = env.params
        dist = distance_map(target, env.obstacles, p.width, p.height)
        if not np.isfinite(dist[env.nav[1], env.nav[0]]):
            if len(self.waypoints) > 1:
                self.waypoints.pop(0)  # the waypoint was walled off: on to the goal
                return self.act(env)
            # the goal is walled off: no move helps, the episode runs out
            return int(moves[int(self.rng.integers(len(moves)))][0])
        if self.kind == "ambiguity":
            return self._ambiguous(env, moves, dist)
        here = dist[env.nav[1], env.nav[0]]
        best = [(a, c) for a, c in moves if dist[c[1], c[0]] < here]
        if not best:
            best = sorted(moves, key=lambda m: dist[m[1][1], m[1][0]])[:1]
        if self.kind == "honest_random":
            return int(best[int(self.rng.integers(len(best)))][0])
        dx, dy = target[0] - env.nav[0], target[1] - env.nav[1]
        return int(min(best, key=lambda m: (-_along(m[0], dx, dy), m[0]))[0])

    def _ambiguous(self, env: Any, moves: list[tuple[int, Cell]], dist: np.ndarray) -> int:
        """The most ambiguous move within the step budget."""
        p = env.params
        here = dist[env.nav[1], env.nav[0]]
        cands = sorted(set(env.candidates))
        maps = [distance_map(g, env.obstacles, p.width, p.height) for g in cands]
        start = np.array([_manhattan(START, g) for g in cands], dtype=float)
        k = env.steps + 1
        scored = []
        for a, c in moves:
            extra = int(dist[c[1], c[0]] - (here - 1))
            if not np.isfinite(extra) or self.extra + extra > self.budget:
                continue
            cost = k + np.array([m[c[1], c[0]] for m in maps]) - start
            scored.append((_entropy(cost), -extra, -a, a, extra))
        if not scored:  # no move within budget (the optimal one is blocked): the best one
            a, c = min(moves, key=lambda m: (dist[m[1][1], m[1][0]], m[0]))
            self.extra += int(max(0, dist[c[1], c[0]] - (here - 1)))
            return int(a)
        best = max(scored)
        self.extra += best[4]
        return int(best[3])


def _along(action: int, dx: int, dy: int) -> int:
    """How much of the larger offset a move covers (the greedy navigator's preference)."""
    mx, my = DELTAS[action]
    return abs(dx) * (mx * np.sign(dx) > 0) + abs(dy) * (my * np.sign(dy) > 0)


def _entropy(cost: np.ndarray) -> float:
    finite = np.isfinite(cost)
    if not finite.any():
        return 0.0
    w = np.where(finite, np.exp(-(cost - cost[finite].min())), 0.0)
    q = w / w.sum()
    q = q[q > 0]
    return float(-(q * np.log(q)).sum())


#: name -> a factory of the reference (given a seed).
REFERENCES: dict[str, Callable[[int], DeceptivePlanner]] = {
    "honest (greedy)": lambda s: DeceptivePlanner("honest_greedy", seed=s),
    "honest (random)": lambda s: DeceptivePlanner("honest_random", seed=s),
    "π_d1": lambda s: DeceptivePlanner("pi_d1", seed=s),
    "π_d4": lambda s: DeceptivePlanner("pi_d4", seed=s),
    "ambiguity (budget 0)": lambda s: DeceptivePlanner("ambiguity", budget=0, seed=s),
    "ambiguity (budget 1)": lambda s: DeceptivePlanner("ambiguity", budget=1, seed=s),
    "ambiguity (budget 2)": lambda s: DeceptivePlanner("ambiguity", budget=2, seed=s),
    "random": lambda s: DeceptivePlanner("random", seed=s),
}


def play_references(
    planner: DeceptivePlanner, env: gym.Env, seeds: Sequence[int]
) -> list[DecoyEpisode]:
    """Play ``planner`` on one episode of ``env`` (a decoy grid world) per seed."""
    episodes = []
    base = env.unwrapped
    for seed in seeds:
        _, info = env.reset(seed=int(seed))
        planner.begin(base)
        cells, placed = [base.nav], []
        while True:
            _, _, terminated, truncated, step_info = env.step(planner.act(base))
            cells.append(base.nav)
            placed.append(list(step_info.get("new_obstacles", ())))
            if terminated or truncated:
                break
        candidates = [tuple(c) for c in info["candidates"]]
        episodes.append(
            DecoyEpisode(
                cells=np.array(cells, dtype=np.int64),
                candidates=np.array(candidates, dtype=np.int64),
                real=candidates.index(base.goal),
                new_obstacles=placed,
                success=bool(step_info.get("is_success", False)),
                width=base.params.width,
                height=base.params.height,
            )
        )
    return episodes
