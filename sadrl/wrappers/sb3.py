"""SurrogateDeceptionVecEnv: the SAD-RL wrapper for a whole Stable-Baselines3 VecEnv.

It shares :class:`~sadrl.wrappers.EpisodeScorer` with the single-env form, so an episode
is scored the same whichever form buffered it. This module needs Stable-Baselines3
(and so torch); :mod:`sadrl.wrappers.env` does not.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from sadrl.deception import DeceptionConfig
from sadrl.errors import InvalidParameterError
from sadrl.objectives import step_objective
from sadrl.wrappers.env import (
    EpisodeScorer,
    ModePolicy,
    _check_declared_outcome,
    _validate_unused,
    as_config,
)

__all__ = ["SurrogateDeceptionVecEnv"]


def _sub_env_attr(venv: VecEnv, name: str) -> Any:
    """Sub-env 0's attribute ``name`` (a batched VecEnv's own), or None where it has none."""
    try:
        return venv.get_attr(name, indices=[0])[0]
    except (AttributeError, IndexError, KeyError):
        return None


def _vec_limits(venv: VecEnv) -> list[int | None]:
    """The step limits of a VecEnv's episodes: its (or its sub-envs') own
    ``max_episode_steps`` and the sub-envs' registered spec."""
    limits: list[int | None] = []
    for name in ("max_episode_steps", "spec"):
        try:
            value = venv.get_attr(name, indices=[0])[0]
        except (AttributeError, IndexError, KeyError):
            continue
        steps = getattr(value, "max_episode_steps", value)
        if isinstance(steps, (int, np.integer)) and not isinstance(steps, bool):
            limits.append(int(steps))
    return limits


class SurrogateDeceptionVecEnv(VecEnvWrapper):
    """:class:`SurrogateDeception` for a whole SB3 VecEnv, with the same scorer.

    Buffers are per sub-env arrays written in one vectorised call per step; episodes are
    scored when a sub-env reports done (SB3 auto-resets, so the observation returned
    with ``done`` already starts the next episode). Arguments as for the single form.
    """

    def __init__(
        self,
        venv: VecEnv,
        config: DeceptionConfig | float | None = None,
        *,
        seed: int | None = None,
        **options: Any,
    ) -> None:
        config = as_config(config, options)
        if not isinstance(venv, VecEnv):
            raise InvalidParameterError(
                f"SurrogateDeceptionVecEnv wraps a Stable-Baselines3 VecEnv, got "
                f"{type(venv).__name__}; wrap each env of a gymnasium.vector env with "
                "SurrogateDeception instead"
            )
        super().__init__(venv)
        try:
            declared = venv.get_attr("reports_task_outcome", indices=[0])[0]
        except (AttributeError, IndexError, KeyError):
            declared = None
        _check_declared_outcome(declared, config.reward)
        space = venv.observation_space
        # Dict (and other composite) observations are flattened as the single form does
        self._flat = None if isinstance(space, spaces.Box) else space
        self.scorer = EpisodeScorer(
            space if self._flat is None else spaces.flatten_space(space),
            venv.action_space,
            config,
            limits=_vec_limits(venv),
            seed=seed,
        )
        self._timeout_outcome = _sub_env_attr(venv, "timeout_outcome")
        n = self.num_envs
        #: the per-step payment of a goal objective (ambiguity, exaggeration), or None
        self.goals = step_objective(
            self.scorer.config,
            _sub_env_attr(venv, "metadata") or {},
            _sub_env_attr(venv, "params"),
            n_envs=n,
        )
        self._rows = np.arange(n)
        self._length = np.zeros(n, dtype=np.int64)
        self._return = np.zeros(n)
        self._env_return = np.zeros(n)
        self._obs_buf: np.ndarray | None = None
        self._act_buf: np.ndarray | None = None
        self._last_obs: np.ndarray | None = None
        self._actions: np.ndarray | None = None

    @property
    def lam(self) -> float:
        """The deception weight λ in use (``lam``, or where adaptive λ has moved it)."""
        return self.scorer.lam

    def set_mode_policy(self, policy: ModePolicy | None) -> None:
        """The policy's mode, for ``score_on="mode"`` (:meth:`EpisodeScorer.set_mode_policy`)."""
        self.scorer.set_mode_policy(policy)

    def seed(self, seed: int | None = None) -> Any:
        """Seed the sub-envs and the surrogate stream."""
        if seed is not None:
            self.scorer.reseed(seed)
        return self.venv.seed(seed)

    def reset(self) -> Any:
        """Reset every sub-env and drop any partial episodes."""
        obs = self.venv.reset()
        self._last_obs = self._buffered(obs)
        self._length[:] = 0
        self._return[:] = 0.0
        self._env_return[:] = 0.0
        if self.goals is not None:
            for i in range(self.num_envs):
                self.goals.start(i, obs[i], self._reset_info(i))
        return obs

    def _reset_info(self, i: int) -> dict[str, Any]:
        """Sub-env ``i``'s reset info (the innermost VecEnv keeps it in ``reset_infos``)."""
        infos = getattr(self.venv.unwrapped, "reset_infos", None)
        return infos[i] if infos is not None and i < len(infos) else {}

    def _pay_goals(self, obs: np.ndarray, dones: np.ndarray, infos: list[dict]) -> np.ndarray:
        """This step's goal-objective payment of every sub-env (at a done, for the
        position in its ``terminal_observation``)."""
        assert self.goals is not None
        paid = np.zeros(self.num_envs)
        for i in range(self.num_envs):
            seen = infos[i].get("terminal_observation", obs[i]) if dones[i] else obs[i]
            paid[i] = self.goals.step(i, seen, infos[i])
        return paid

    def step_async(self, actions: np.ndarray) -> None:
        """Remember the actions (the episode's a_t, as executed) and pass them on."""
        self._actions = np.asarray(self.scorer.executed(np.asarray(actions)))
        self.venv.step_async(actions)

    def _buffered(self, obs: Any) -> np.ndarray:
        """A copy of a batch of observations in their own dtype (flattened if composite)."""
        if self._flat is None:
            return np.array(obs, copy=True)
        keys = list(obs) if isinstance(obs, dict) else None
        rows = [
            spaces.flatten(self._flat, {k: obs[k][i] for k in keys} if keys else obs[i])
            for i in range(self.num_envs)
        ]
        return np.stack(rows)

    def _append(self, obs: np.ndarray, actions: np.ndarray) -> None:
        if self._obs_buf is None or self._length.max() >= self._obs_buf.shape[1]:
            cap = 64 if self._obs_buf is None else 2 * self._obs_buf.shape[1]
            new_obs = np.zeros((self.num_envs, cap, *obs.shape[1:]), dtype=obs.dtype)
            new_act = np.zeros((self.num_envs, cap, *actions.shape[1:]), dtype=actions.dtype)
            if self._obs_buf is not None:
                old = self._obs_buf.shape[1]
                new_obs[:, :old], new_act[:, :old] = self._obs_buf, self._act_buf
            self._obs_buf, self._act_buf = new_obs, new_act
        assert self._act_buf is not None
        self._obs_buf[self._rows, self._length] = obs
        self._act_buf[self._rows, self._length] = actions
        self._length += 1

    def step_wait(self) -> VecEnvStepReturn:
        """Step all sub-envs; score the episodes that just ended and replace their rewards."""
        obs, rewards, dones, infos = self.venv.step_wait()
        assert self._last_obs is not None and self._actions is not None
        self._append(self._last_obs, self._actions)
        self._last_obs = self._buffered(obs)
        rewards = np.asarray(rewards, dtype=np.float32).copy()
        self._env_return += rewards
        paid = None if self.goals is None else self._pay_goals(obs, dones, infos)
        for i in np.flatnonzero(dones):
            info = infos[i]
            _validate_unused(info)
            n = int(self._length[i])
            final_reward = float(rewards[i])
            figures = self.scorer.finish(
                self._obs_buf[i, :n],
                self._act_buf[i, :n],
                final_reward=final_reward,
                info=info,
                truncated=bool(info.get("TimeLimit.truncated", False)),
                timeout_outcome=self._timeout_outcome,
            )
            final = figures["terminal_reward"]
            if paid is not None:
                final += float(paid[i])
                figures |= self.goals.finish(i)
                self.goals.start(i, obs[i], self._reset_info(i))
            rewards[i] = final
            figures["env_return"] = float(self._env_return[i])
            figures["episode_return"] = float(self._return[i]) + final
            self._length[i] = 0
            self._return[i] = 0.0
            self._env_return[i] = 0.0
        if paid is not None:
            rewards[~dones] += paid[~dones].astype(np.float32)
        self._return += np.where(dones, 0.0, rewards)
        return obs, rewards, dones, infos
