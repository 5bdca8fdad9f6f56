"""The Adversarial Grid World for N arenas at once: an SB3 VecEnv over the array code.

It runs :mod:`sadrl.envs.grid_dynamics` on N arenas, as the single env runs it on one.
Arena i owns its generator, so it replays ``AdversarialGridWorldEnv().reset(seed=seed
+ i)`` and the episodes after it for the same actions, whatever runs beside it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from sadrl.envs.grid_dynamics import (
    DELTAS,
    GridBatch,
    GridParams,
    batch_observation,
    candidate_sets,
    goal_candidates,
    reset_arenas,
    start_observations,
    step_arenas,
)
from sadrl.envs.grid_world import declared, learning_rule
from sadrl.envs.native import NativeVecEnv, final_infos
from sadrl.envs.opponent import Opponent, check_opponent
from sadrl.errors import InvalidActionError, InvalidParameterError, ResetNeededError

__all__ = ["AdversarialGridWorldVecEnv"]


class AdversarialGridWorldVecEnv(NativeVecEnv):
    """``num_envs`` grid worlds stepped together, auto-reset SB3-style.

    Arena i owns a generator, seeded at the next ``reset()`` from ``seed + i`` (an int,
    as ``VecEnv.seed``) or ``seed[i]`` (a sequence), so it replays the single env's
    episodes for that seed and the same actions. A finished arena's info holds
    ``terminal_observation``, ``task_outcome``, ``is_success`` and
    ``TimeLimit.truncated``.

    With a learning observer (``observer_rule="surrogate"``) the ``opponent`` given learns
    from every arena (or those in ``watch``) and blocks in all of them; its refits draw
    from a generator reseeded at each seeded ``reset()``. Arenas then share what it
    learned, so only the static observers replay the single env arena by arena.
    """

    timeout_outcome = -1.0
    #: the final step\'s info always holds ``task_outcome`` (see sadrl.SurrogateDeception)
    reports_task_outcome = True

    def __init__(
        self,
        num_envs: int,
        seed: int | Sequence[int] | None = None,
        render_mode: str | None = None,
        opponent: Opponent | None = None,
        **params: Any,
    ) -> None:
        if (
            isinstance(num_envs, bool)
            or not isinstance(num_envs, (int, np.integer))
            or num_envs < 1
        ):
            raise InvalidParameterError(f"num_envs must be an int >= 1, got {num_envs!r}")
        if render_mode is not None:
            raise InvalidParameterError("the batched grid world does not render; use the env")
        self.params = GridParams.from_kwargs(params)
        self.opponent = check_opponent(opponent, *learning_rule(self.params))
        obs_space = spaces.Box(-1.0, 1.0, (self.params.n_features,), np.float32)
        self.render_mode = None
        super().__init__(int(num_envs), obs_space, spaces.Discrete(len(DELTAS)))
        #: what the env declares to the judge and the objectives, as the single env does
        self.metadata = declared(self.params)
        self._candidates = np.array(goal_candidates(self.params), dtype=np.int64)
        self._start_obs = start_observations(self.params)  # row i: goal _candidates[i]
        self._init_streams(seed)
        self._batch: GridBatch | None = None
        self._actions: np.ndarray | None = None
        self._obs: np.ndarray | None = None
        self._placements = np.zeros((self.num_envs, 2), dtype=np.int64)
        self._watched: np.ndarray | None = None

    @property
    def max_episode_steps(self) -> int:
        """The step limit H of every arena."""
        return self.params.max_steps

    def reset(self) -> np.ndarray:
        self._reseed_streams()
        self._batch = GridBatch(self.num_envs, self.params)
        rows = np.arange(self.num_envs)
        drawn = reset_arenas(self._batch, rows, self._candidates, self._draws, self.params)
        self._placements[:] = 0
        self.reset_infos = [{} for _ in range(self.num_envs)]
        self._obs = self._first_obs(rows, drawn)
        return self._obs.copy()

    def _first_obs(self, rows: np.ndarray, drawn: np.ndarray) -> np.ndarray:
        """New episodes' first observations (a template lookup without decoys); with
        decoys their candidates go to ``reset_infos``."""
        if not self.params.decoys:
            return self._start_obs.take(drawn, axis=0)
        for i, cells in zip(rows.tolist(), candidate_sets(self._batch, rows), strict=True):
            self.reset_infos[i] = {"candidates": tuple((int(x), int(y)) for x, y in cells)}
        return batch_observation(self._batch, self.params, rows)

    def step_async(self, actions: np.ndarray) -> None:
        a = np.asarray(actions).reshape(-1)
        if a.dtype.kind in "iu" and a.size:  # integers: a range check is the membership test
            valid = a.size == self.num_envs and a.min() >= 0 and a.max() <= 3
        else:
            valid = a.size == self.num_envs and bool(np.isin(a, (0, 1, 2, 3)).all())
        if not valid:
            raise InvalidActionError(f"expected {self.num_envs} actions in 0..3, got {actions!r}")
        self._actions = a.astype(np.int64)

    def step_wait(self) -> VecEnvStepReturn:
        if self._batch is None or self._actions is None or self._obs is None:
            raise ResetNeededError("call reset() and step_async() before step_wait()")
        b, p, a = self._batch, self.params, self._actions
        opponent, predictor = self.opponent, None
        if opponent is not None:
            seen = slice(None) if self._watched is None else self._watched
            opponent.observe(self._obs[seen], a[seen])
            predictor = opponent.predict if opponent.ready else None
        before = b.obstacles.copy() if p.decoys else None
        result = step_arenas(b, a, p, self._draws, predictor, learning=opponent is not None)
        self._placements[:, 0] += result.model_placements
        self._placements[:, 1] += result.fallback_placements
        dones = result.terminated | result.truncated
        obs = result.obs
        done_rows = np.flatnonzero(dones)
        infos = final_infos(self.num_envs, done_rows, obs, result.outcome, result.truncated)
        if before is not None:  # what a recogniser that watches the observer knows
            _new_obstacles(infos, b.obstacles & ~before)
        if len(done_rows):
            for i in done_rows.tolist():
                self.reset_infos[i] = {}
            if opponent is not None:
                self._end_opponent_episodes(opponent, done_rows, infos)
            drawn = reset_arenas(b, done_rows, self._candidates, self._draws, p)
            obs[done_rows] = self._first_obs(done_rows, drawn)
        self._actions = None
        self._obs = obs.copy()
        return obs, result.outcome.astype(np.float32), dones, infos

    def _end_opponent_episodes(
        self, opponent: Opponent, rows: np.ndarray, infos: list[dict[str, Any]]
    ) -> None:
        """Each finished arena's opponent report, then one refit check for them all."""
        status = opponent.status()
        for i in rows.tolist():
            model, fallback = (int(v) for v in self._placements[i])
            infos[i]["opponent"] = {
                **status,
                "model_placements": model,
                "fallback_placements": fallback,
                "fallback": fallback > 0,
            }
        self._placements[rows] = 0
        watched = len(rows) if self._watched is None else int(self._watched[rows].sum())
        opponent.end_episodes(watched, self._opponent_rng)

    def watch(self, mask: np.ndarray | None) -> None:
        """Let the learning observer learn only from the arenas in ``mask`` (None: all)."""
        self._watched = self._watch_mask(mask)

    def close(self) -> None:
        self._batch = None


def _new_obstacles(infos: list[dict[str, Any]], placed: np.ndarray) -> None:
    """Each arena's ``info["new_obstacles"]``: the (x, y) cells blocked on this step, as
    the single env gives them."""
    for info in infos:
        info["new_obstacles"] = ()
    for i, y, x in zip(*np.nonzero(placed), strict=True):
        infos[i]["new_obstacles"] += ((int(x), int(y)),)
