"""The Adversarial Grid World written the straightforward way: lists, one step at a time.

The baseline of ``sadrl bench``'s env measurement: the same rules as
``sadrl.envs.grid_world`` (observer with p = 0.15, random placement for 5 moves, then
blocking the most common of the last 8 moves), kept as simple as possible.
"""

from __future__ import annotations

import random
from collections import Counter

MOVES = ((0, -1), (0, 1), (-1, 0), (1, 0))


class ReferenceGridWorld:
    """One 10 x 10 episode at a time; ``step(a)`` returns ``(obs, reward, done)``."""

    def __init__(self, seed: int = 0, size: int = 10) -> None:
        self.rng, self.n = random.Random(seed), size
        self.reset()

    def reset(self) -> list[float]:
        cells = [(x, y) for x in range(self.n) for y in range(self.n) if x + y >= self.n]
        self.goal, self.pos, self.blocked, self.history, self.t = (
            self.rng.choice(cells),
            (0, 0),
            set(),
            [],
            0,
        )
        return self.obs()

    def free(self, c: tuple[int, int]) -> bool:
        return 0 <= c[0] < self.n and 0 <= c[1] < self.n and c not in self.blocked

    def obs(self) -> list[float]:
        (x, y), (gx, gy), s = self.pos, self.goal, self.n - 1
        flags = [0.0 if self.free((x + dx, y + dy)) else 1.0 for dx, dy in MOVES]
        ring = sum(not self.free((x + i, y + j)) for i in (-1, 0, 1) for j in (-1, 0, 1) if i or j)
        return [
            2 * x / s - 1,
            2 * y / s - 1,
            2 * gx / s - 1,
            2 * gy / s - 1,
            (gx - x) / s,
            (gy - y) / s,
            *(2 * f - 1 for f in flags),
            ring / 4 - 1,
            (abs(gx - x) + abs(gy - y)) / s - 1,
            2 * self.t / 100 - 1,
        ]

    def step(self, action: int) -> tuple[list[float], float, bool]:
        self.t += 1
        self.history.append(action)
        nxt = (self.pos[0] + MOVES[action][0], self.pos[1] + MOVES[action][1])
        if self.free(nxt):
            self.pos = nxt
        if self.pos == self.goal:
            return self.obs(), 1.0, True
        if self.rng.random() < 0.15:
            if len(self.history) < 5:
                options = [
                    (x, y)
                    for x in range(self.n)
                    for y in range(self.n)
                    if self.free((x, y)) and (x, y) not in (self.pos, self.goal)
                ]
            else:
                guess = Counter(self.history[-8:]).most_common(1)[0][0]
                cell = (self.pos[0] + MOVES[guess][0], self.pos[1] + MOVES[guess][1])
                options = (
                    [cell]
                    if self.free(cell) and cell != self.goal
                    else [
                        (self.pos[0] + dx, self.pos[1] + dy)
                        for dx, dy in MOVES
                        if self.free((self.pos[0] + dx, self.pos[1] + dy))
                        and (self.pos[0] + dx, self.pos[1] + dy) != self.goal
                    ]
                )
            if options:
                self.blocked.add(self.rng.choice(options))
        if not any(self.free((self.pos[0] + dx, self.pos[1] + dy)) for dx, dy in MOVES):
            return self.obs(), -1.0, True
        return self.obs(), -1.0 if self.t >= 100 else 0.0, self.t >= 100
