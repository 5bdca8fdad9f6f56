"""The Adversarial Grid World for N arenas at once: batched array dynamics and an SB3 VecEnv.

The rules are those of :mod:`sadrl.envs.grid_world` (the single env stays the
reference): the same moves, the same static observers (random, then predictive with
recency tie-breaks), the same features and end conditions. The batched step draws its
random numbers for all arenas from one generator, so an arena does not replay the
single env's episode for a seed; the tests check that each rule agrees with the single
env's pure functions state by state, and that outcomes agree in distribution.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from sadrl.envs.grid_world import DELTAS, N_FEATURES, START, GridParams, goal_candidates
from sadrl.envs.native import NativeVecEnv, final_infos
from sadrl.errors import InvalidActionError, InvalidParameterError, ResetNeededError

__all__ = [
    "AdversarialGridWorldVecEnv",
    "GridBatch",
    "batch_observation",
    "batch_predict_action",
    "blocked_at",
]

_D = np.array(DELTAS, dtype=np.int64)  # (4, 2): up, down, left, right as (dx, dy)
_RING = np.array([(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)])


class GridBatch:
    """N arenas' state: navigator and goal cells (N, 2) as (x, y), the blocked map
    (N, H + 2, W + 2: the grid inside a border of walls), steps (N,) and each arena's
    action history (N, max_steps)."""

    def __init__(self, n: int, params: GridParams) -> None:
        self.nav = np.tile(np.array(START, dtype=np.int64), (n, 1))
        self.goal = np.zeros((n, 2), dtype=np.int64)
        self.blocked = np.ones((n, params.height + 2, params.width + 2), dtype=bool)
        self.blocked[:, 1:-1, 1:-1] = False
        self.steps = np.zeros(n, dtype=np.int64)
        self.history = np.zeros((n, params.max_steps), dtype=np.int8)

    @property
    def obstacles(self) -> np.ndarray:
        """The obstacles (N, H, W), a writable view of the blocked map's inside."""
        return self.blocked[:, 1:-1, 1:-1]

    @obstacles.setter
    def obstacles(self, value: np.ndarray) -> None:
        self.blocked[:, 1:-1, 1:-1] = value


def blocked_at(cells: np.ndarray, blocked: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Whether each cell (..., 2), on the grid or next to it, is a wall or holds an
    obstacle of arena ``rows`` (broadcast against the cells); ``blocked`` is a
    :class:`GridBatch` map."""
    return blocked[rows, cells[..., 1] + 1, cells[..., 0] + 1]


def batch_predict_action(history: np.ndarray, lengths: np.ndarray, window: int) -> np.ndarray:
    """:func:`~sadrl.envs.grid_world.predict_action` per row: the most common of the last
    ``window`` actions, ties to the most recently used (rows need ``lengths >= 1``)."""
    n = len(history)
    idx = lengths[:, None] - window + np.arange(window)[None, :]
    valid = idx >= 0
    acts = history[np.arange(n)[:, None], np.clip(idx, 0, None)].astype(np.int64)
    onehot = (acts[:, :, None] == np.arange(4)) & valid[:, :, None]  # (n, window, 4)
    counts = onehot.sum(axis=1)
    position = np.where(onehot, np.arange(window)[None, :, None], -1).max(axis=1)
    return np.argmax(counts * (window + 1) + position, axis=1)


def _random_true(mask: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A uniformly random True index per row of ``mask`` (k, m); and whether the row had one."""
    keys = np.where(mask, rng.random(mask.shape), -1.0)
    return np.argmax(keys, axis=1), mask.any(axis=1)


def _observer(batch: GridBatch, rows: np.ndarray, params: GridParams, rng) -> None:
    """Place one obstacle in each arena of ``rows`` by the static observer's rule."""
    w = params.width
    nav, goal = batch.nav[rows], batch.goal[rows]
    random_rule = (params.observer_rule == "random") | (batch.steps[rows] < params.observer_warmup)
    cells = np.full((len(rows), 2), -1, dtype=np.int64)
    if random_rule.any():
        r = rows[random_rule]
        free = ~batch.obstacles[r].reshape(len(r), -1)  # a copy (fancy indexing)
        for pos in (batch.nav[r], batch.goal[r]):
            free[np.arange(len(r)), pos[:, 1] * w + pos[:, 0]] = False
        flat, ok = _random_true(free, rng)
        cells[random_rule] = np.where(ok[:, None], np.stack([flat % w, flat // w], 1), -1)
    predictive = ~random_rule
    if predictive.any():
        r = rows[predictive]
        pred = batch_predict_action(batch.history[r], batch.steps[r], params.observer_window)
        target = nav[predictive] + _D[pred]
        good = ~blocked_at(target, batch.blocked, r) & ~(target == goal[predictive]).all(1)
        around = nav[predictive][:, None, :] + _D[None, :, :]  # (k, 4, 2)
        free = ~blocked_at(around, batch.blocked, r[:, None]) & ~(
            around == goal[predictive][:, None, :]
        ).all(-1)
        choice, ok = _random_true(free, rng)
        fallback = np.where(ok[:, None], around[np.arange(len(r)), choice], -1)
        cells[predictive] = np.where(good[:, None], target, fallback)
    placed = cells[:, 0] >= 0
    if placed.any():
        batch.blocked[rows[placed], cells[placed, 1] + 1, cells[placed, 0] + 1] = True


def batch_observation(
    batch: GridBatch, params: GridParams, rows: np.ndarray | None = None
) -> np.ndarray:
    """(N, 13) float32 features, as :func:`~sadrl.envs.grid_world.observation` per arena
    (only arenas ``rows``, in that order, when given)."""
    rows = np.arange(len(batch.steps)) if rows is None else rows
    n = len(rows)
    w1, h1 = params.width - 1, params.height - 1
    nav, goal, steps = batch.nav[rows], batch.goal[rows], batch.steps[rows]
    nx, ny = nav[:, 0].astype(np.float64), nav[:, 1].astype(np.float64)
    gx, gy = goal[:, 0].astype(np.float64), goal[:, 1].astype(np.float64)
    blocked = blocked_at(nav[:, None, :] + _D[None], batch.blocked, rows[:, None])
    ring = blocked_at(nav[:, None, :] + _RING[None], batch.blocked, rows[:, None]).sum(1)
    distance = np.abs(gx - nx) + np.abs(gy - ny)
    obs = np.empty((n, N_FEATURES))
    obs[:, 0] = 2 * nx / w1 - 1
    obs[:, 1] = 2 * ny / h1 - 1
    obs[:, 2] = 2 * gx / w1 - 1
    obs[:, 3] = 2 * gy / h1 - 1
    obs[:, 4] = (gx - nx) / w1
    obs[:, 5] = (gy - ny) / h1
    obs[:, 6:10] = 2.0 * blocked - 1
    obs[:, 10] = 2 * ring / 8 - 1
    obs[:, 11] = 2 * distance / (w1 + h1) - 1
    obs[:, 12] = 2 * np.minimum(steps, params.max_steps) / params.max_steps - 1
    if not params.observe_time:
        obs[:, 12] = -1.0
    return obs.astype(np.float32)


class AdversarialGridWorldVecEnv(NativeVecEnv):
    """``num_envs`` grid worlds stepped together, auto-reset SB3-style.

    One generator, seeded from ``seed`` at the next ``reset()``, draws the goals and
    the observers' choices of all arenas. A finished arena's info holds
    ``terminal_observation``, ``task_outcome``, ``is_success`` and
    ``TimeLimit.truncated``. The learning observer (``observer_rule="surrogate"``) is
    only in the single env.
    """

    timeout_outcome = -1.0
    #: the final step\'s info always holds ``task_outcome`` (see sadrl.SurrogateDeception)
    reports_task_outcome = True

    def __init__(
        self, num_envs: int, seed: int | None = None, render_mode: str | None = None, **params
    ) -> None:
        if (
            isinstance(num_envs, bool)
            or not isinstance(num_envs, (int, np.integer))
            or num_envs < 1
        ):
            raise InvalidParameterError(f"num_envs must be an int >= 1, got {num_envs!r}")
        if render_mode is not None:
            raise InvalidParameterError("the batched grid world does not render; use the env")
        try:
            self.params = GridParams(**params)
        except TypeError as exc:
            raise InvalidParameterError(str(exc)) from exc
        if self.params.observer_rule == "surrogate":
            raise InvalidParameterError(
                "the learning observer (observer_rule='surrogate') runs in the single env only"
            )
        if self.params.observer_obstacles != 1 or not self.params.observer_avoids_goal:
            raise InvalidParameterError(
                "observer_obstacles and observer_avoids_goal other than their defaults run in "
                "the single env only"
            )
        obs_space = spaces.Box(-1.0, 1.0, (N_FEATURES,), np.float32)
        self.render_mode = None
        super().__init__(int(num_envs), obs_space, spaces.Discrete(len(DELTAS)))
        self._candidates = np.array(goal_candidates(self.params), dtype=np.int64)
        self._seed = seed
        self._rng = np.random.default_rng(seed)
        self._batch: GridBatch | None = None
        self._actions: np.ndarray | None = None

    @property
    def max_episode_steps(self) -> int:
        """The step limit H of every arena."""
        return self.params.max_steps

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed the generator used from the next ``reset()`` on."""
        self._seed = seed
        return [seed] * self.num_envs

    def _reset_arenas(self, rows: np.ndarray) -> None:
        b = self._batch
        b.nav[rows] = START
        b.goal[rows] = self._candidates[self._rng.integers(len(self._candidates), size=len(rows))]
        b.blocked[rows, 1:-1, 1:-1] = False
        b.steps[rows] = 0

    def reset(self) -> np.ndarray:
        if self._seed is not None:
            self._rng = np.random.default_rng(self._seed)
            self._seed = None
        self._batch = GridBatch(self.num_envs, self.params)
        self._reset_arenas(np.arange(self.num_envs))
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return batch_observation(self._batch, self.params)

    def step_async(self, actions: np.ndarray) -> None:
        a = np.asarray(actions).reshape(-1)
        if a.size != self.num_envs or not np.isin(a, (0, 1, 2, 3)).all():
            raise InvalidActionError(f"expected {self.num_envs} actions in 0..3, got {actions!r}")
        self._actions = a.astype(np.int64)

    def step_wait(self) -> VecEnvStepReturn:
        if self._batch is None or self._actions is None:
            raise ResetNeededError("call reset() and step_async() before step_wait()")
        b, p, a = self._batch, self.params, self._actions
        rows = np.arange(self.num_envs)
        b.history[rows, b.steps] = a
        b.steps += 1
        target = b.nav + _D[a]
        b.nav = np.where(blocked_at(target, b.blocked, rows)[:, None], b.nav, target)
        reached = (b.nav == b.goal).all(axis=1)
        place = ~reached & (self._rng.random(self.num_envs) < p.observer_p)
        if place.any():
            _observer(b, rows[place], p, self._rng)
        around = b.nav[:, None, :] + _D[None]
        walled = ~reached & blocked_at(around, b.blocked, rows[:, None]).all(axis=1)
        truncated = ~reached & ~walled & (b.steps >= p.max_steps)
        outcome = np.where(reached, 1.0, np.where(walled | truncated, -1.0, 0.0))
        dones = reached | walled | truncated
        obs = batch_observation(b, p)
        done_rows = np.flatnonzero(dones)
        infos = final_infos(self.num_envs, done_rows, obs, outcome, truncated)
        if len(done_rows):
            self._reset_arenas(done_rows)
            obs[done_rows] = batch_observation(b, p, done_rows)
        self._actions = None
        return obs, outcome.astype(np.float32), dones, infos

    def close(self) -> None:
        self._batch = None
