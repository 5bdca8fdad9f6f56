"""Sharks and Minnows written the straightforward way: one arena, scalar Python maths.

The baseline of ``sadrl bench``'s env measurement: the same rules as
``sadrl.envs.sam_dynamics`` (Dubins cars integrated exactly, pure pursuit, walls,
capture), without arrays or batching.
"""

from __future__ import annotations

import math
import random


class ReferenceSharksAndMinnows:
    """One arena; ``step((a0, a1))`` returns ``(obs, reward, done)``."""

    W = H = 50.0
    DT, V_MIN, V_MAX, R_MIN, SHARK_R, CAPTURE, MAX_STEPS = 0.1, 0.5, 2.0, 2.0, 10.0, 4.0, 6000

    def __init__(self, seed: int = 0) -> None:
        self.rng = random.Random(seed)
        self.reset()

    def reset(self) -> list[float]:
        self.mx, self.my, self.mh = 1.0, self.rng.uniform(1, self.H - 1), 0.0
        self.sx, self.sy, self.sh = self.W - 1.0, self.rng.uniform(1, self.H - 1), math.pi
        self.t = 0
        return self.obs()

    @staticmethod
    def _move(x: float, y: float, h: float, v: float, w: float, dt: float):
        half = 0.5 * w * dt
        chord = v * dt * (math.sin(half) / half if half else 1.0)
        mid = h + half
        return x + chord * math.cos(mid), y + chord * math.sin(mid), mid + half

    def obs(self) -> list[float]:
        dx, dy = self.sx - self.mx, self.sy - self.my
        d = math.hypot(dx, dy)
        return [
            self.mx / self.W * 2 - 1,
            self.my / self.H * 2 - 1,
            math.cos(self.mh),
            math.sin(self.mh),
            self.sx / self.W * 2 - 1,
            self.sy / self.H * 2 - 1,
            math.cos(self.sh),
            math.sin(self.sh),
            dx / self.W,
            dy / self.H,
            d / math.hypot(self.W, self.H) * 2 - 1,
            (self.W - self.mx) / self.W * 2 - 1,
        ]

    def step(self, action: tuple[float, float]) -> tuple[list[float], float, bool]:
        a0, a1 = (max(-1.0, min(1.0, a)) for a in action)
        v = self.V_MIN + (a0 + 1) / 2 * (self.V_MAX - self.V_MIN)
        bearing = math.atan2(self.my - self.sy, self.mx - self.sx)
        err = (bearing - self.sh + math.pi) % (2 * math.pi) - math.pi
        limit = self.V_MAX / self.SHARK_R
        w_shark = max(-limit, min(limit, err / self.DT))
        self.mx, self.my, self.mh = self._move(
            self.mx, self.my, self.mh, v, a1 * v / self.R_MIN, self.DT
        )
        self.sx, self.sy, self.sh = self._move(
            self.sx, self.sy, self.sh, self.V_MAX, w_shark, self.DT
        )
        self.t += 1
        if self.mx >= self.W and 0 <= self.my <= self.H:
            return self.obs(), 1.0, True
        if self.mx < 0 or not 0 <= self.my <= self.H:
            return self.obs(), -1.0, True
        if math.hypot(self.sx - self.mx, self.sy - self.my) < self.CAPTURE:
            return self.obs(), -1.0, True
        return self.obs(), 1e-5 * self.mx / self.W, self.t >= self.MAX_STEPS
