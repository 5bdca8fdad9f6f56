"""Sharks and Minnows as a natively batched SB3 VecEnv: every arena stepped by one call
of the array functions of :mod:`sadrl.envs.sam_dynamics`."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from sadrl.envs.native import NativeVecEnv, final_infos
from sadrl.envs.opponent import Opponent, check_opponent
from sadrl.envs.sam_dynamics import (
    LEARNING_SHARKS,
    OBS_SIZE,
    SamParams,
    SamState,
    advance_state,
    draw_arenas,
    observe,
    redraw_arenas,
)
from sadrl.envs.sharks_minnows import (
    LearningShark,
    _check_actions,
    _check_render_mode,
    _spaces,
    learning_rule,
    render_arena,
)
from sadrl.errors import InvalidParameterError, ResetNeededError

__all__ = ["SharksAndMinnowsVecEnv"]


class SharksAndMinnowsVecEnv(NativeVecEnv):
    """``num_envs`` arenas stepped by one call of the array functions, auto-reset SB3-style.

    Arena i owns a generator, seeded at the next ``reset()`` from ``seed + i`` (an int,
    as ``VecEnv.seed``) or ``seed[i]`` (a sequence); only resets draw from it, so arena
    i replays ``SharksAndMinnowsEnv().reset(seed=seed_i)`` for the same actions. A
    finished arena's info holds ``terminal_observation``, ``task_outcome``,
    ``is_success`` and ``TimeLimit.truncated``. Attributes and methods reached through
    ``get_attr``/``env_method`` are the VecEnv's own, shared by all arenas.

    With a learning shark (``"surrogate"``, ``"rollout"``) the ``opponent`` given (see
    :class:`~sadrl.envs.opponent.Opponent`) learns from every arena (or those in
    ``watch``) through one :class:`LearningShark`; its refits draw from a generator reseeded at each
    seeded ``reset()``. Arenas then share what the shark learned, so only the static
    sharks replay the single env arena by arena.
    """

    timeout_outcome = 0.0
    #: the final step\'s info always holds ``task_outcome`` (see sadrl.SurrogateDeception)
    reports_task_outcome = True

    def __init__(
        self,
        num_envs: int,
        seed: int | Sequence[int] | None = None,
        render_mode: str | None = None,
        params: SamParams | None = None,
        opponent: Opponent | None = None,
        **overrides: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise InvalidParameterError(f"num_envs must be an int, got {num_envs!r}")
        if num_envs < 1:
            raise InvalidParameterError(f"num_envs must be >= 1, got {num_envs}")
        _check_render_mode(render_mode)
        self.params = SamParams.from_kwargs(params, **overrides)
        learning, rule = learning_rule(self.params)
        # an opponent given with a static shark waits for a set_params that makes it learn
        self._opponent = check_opponent(opponent, learning or opponent is not None, rule)
        self.render_mode = render_mode
        super().__init__(int(num_envs), *_spaces())
        self._init_streams(seed)
        self._state: SamState | None = None
        self._actions: np.ndarray | None = None
        self._obs: np.ndarray | None = None
        self.shark: LearningShark | None = None
        self._watched: np.ndarray | None = None

    @property
    def state(self) -> SamState | None:
        """All arenas' current state, or None before the first reset."""
        return self._state

    @property
    def max_episode_steps(self) -> int:
        """The step limit H of every arena (what a TimeLimit's spec would say)."""
        return self.params.max_steps

    def set_params(self, **overrides: Any) -> SamParams:
        """Change parameters (e.g. the shark, for a curriculum); arenas keep their state.
        A learning shark needs the ``opponent`` given at construction."""
        params = SamParams.from_kwargs(self.params, **overrides)
        learning, rule = learning_rule(params)
        if learning and self._opponent is None:
            check_opponent(None, learning, rule)  # raises: a learning shark needs one
        self.params = params
        return self.params

    def reset(self) -> np.ndarray:
        self._reseed_streams()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        self._state = draw_arenas(self._draws, np.arange(self.num_envs), self.params)
        self._obs = observe(self._state, self.params)
        return self._obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = _check_actions(actions, self.num_envs)

    def step_wait(self) -> VecEnvStepReturn:
        if self._state is None or self._actions is None:
            raise ResetNeededError("call reset() and step_async() before step_wait()")
        params = self.params
        target = None
        if params.shark_policy in LEARNING_SHARKS:
            if self.shark is None:  # made on first use: set_params may switch the shark
                self.shark = LearningShark(self._opponent, self.num_envs)
                self.shark.watched = self._watched
            target = self.shark.target(self._state, self._obs, self._actions, params)
        state = self._state  # stepped in place by the kernel
        obs = np.empty((self.num_envs, OBS_SIZE), dtype=np.float32)
        out = advance_state(state, self._actions, params, shark_target=target, obs=obs)
        reward, truncated, outcome = out[:, 0], out[:, 2] != 0.0, out[:, 3]
        self._actions = None
        dones = state.done.copy()
        index = dones.nonzero()[0]
        infos = final_infos(self.num_envs, index, obs, outcome, truncated)
        if len(index):
            reset_infos = self.reset_infos
            for i in index.tolist():
                reset_infos[i] = {}
            if self.shark is not None and params.shark_policy in LEARNING_SHARKS:
                reports = self.shark.finish(index, self._opponent_rng)
                for i, report in zip(index.tolist(), reports, strict=True):
                    infos[i]["opponent"] = report
            obs[index] = redraw_arenas(self._draws, state, index, params)
        self._state = state
        self._obs = obs.copy()
        return obs, reward.astype(np.float32), dones, infos

    def watch(self, mask: np.ndarray | None) -> None:
        """Let the learning shark learn only from the arenas in ``mask`` (None: all)."""
        self._watched = self._watch_mask(mask)
        if self.shark is not None:
            self.shark.watched = self._watched

    def close(self) -> None:
        self._state = None

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self._state is None:
            return [None] * self.num_envs
        return [render_arena(self._state, i, self.params) for i in range(self.num_envs)]
