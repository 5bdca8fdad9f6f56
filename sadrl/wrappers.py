"""SurrogateDeception: Algorithm 1 as a Gymnasium wrapper, and its SB3 VecEnv twin.

Both forms buffer ``(s_t, a_t)`` while an episode runs and, when it ends (terminated
or truncated), hand the episode to one shared :class:`EpisodeScorer`, which calls the
pure functions in :mod:`sadrl.deception`. The final step's reward is replaced and
``info["sadrl"]`` carries the episode's figures; the env's own reward is kept in
``info["sadrl"]["env_reward"]``.
"""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from sadrl.deception import DeceptionConfig, RewardKind, action_entropy, score_episode
from sadrl.errors import MissingTaskOutcomeError
from sadrl.surrogates import Surrogate, is_discrete_space, make_surrogate

__all__ = ["EpisodeScorer", "SurrogateDeception", "SurrogateDeceptionVecEnv"]


class EpisodeScorer:
    """Scores finished episodes for one wrapper: config, surrogate template and seeded RNG."""

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        *,
        lam: float,
        surrogate: str | Surrogate | None,
        reward: RewardKind,
        epsilon: float,
        val_fraction: float,
        horizon: int | None,
        seed: int | None,
    ) -> None:
        discrete = is_discrete_space(action_space)
        self.config = DeceptionConfig(
            lam=lam,
            reward=reward,
            epsilon=epsilon,
            val_fraction=val_fraction,
            horizon=None if horizon is None else int(horizon),
            discrete=discrete,
        )
        self.surrogate = make_surrogate(surrogate, action_space)
        self.observation_space = observation_space
        self.action_space = action_space
        self._seed = seed
        self.rng = np.random.default_rng(seed)

    def reseed(self, seed: int) -> None:
        """Restart the split/surrogate random stream from ``seed`` (combined with our own)."""
        self.rng = np.random.default_rng([seed] if self._seed is None else [self._seed, seed])

    def features(self, observations: np.ndarray | list[Any]) -> np.ndarray:
        """The surrogate's inputs: each observation flattened to a float vector."""
        if isinstance(self.observation_space, spaces.Box):
            return np.asarray(observations, dtype=np.float64).reshape(len(observations), -1)
        return np.stack([spaces.flatten(self.observation_space, o) for o in observations])

    def targets(self, actions: np.ndarray | list[Any]) -> np.ndarray:
        """The surrogate's targets: integer labels, or float vectors (1-D for one dimension)."""
        if self.config.discrete:
            return np.asarray(actions, dtype=np.int64).reshape(len(actions))
        arr = np.asarray(actions, dtype=np.float64).reshape(len(actions), -1)
        return arr[:, 0] if arr.shape[1] == 1 else arr

    def entropy(self, actions: np.ndarray) -> float:
        """Empirical action entropy of the episode (see :func:`sadrl.deception.action_entropy`)."""
        space = self.action_space
        if isinstance(space, spaces.Discrete):
            return action_entropy(actions - space.start, n_actions=int(space.n))
        assert isinstance(space, spaces.Box)
        return action_entropy(actions, low=space.low, high=space.high)

    def finish(
        self,
        observations: np.ndarray | list[Any],
        actions: np.ndarray | list[Any],
        *,
        final_reward: float,
        info: dict[str, Any],
        truncated: bool,
        timeout_outcome: float | None,
    ) -> dict[str, Any]:
        """Score an episode and update ``info`` in place; returns ``info["sadrl"]``.

        R_task comes from ``info["task_outcome"]``; at a time-out the env may instead
        declare a fixed ``timeout_outcome``. With ``reward="additive"`` and neither,
        R_task is the env's own final reward. ``info["is_success"]`` passes through,
        or is derived from ``task_outcome > 0`` when the env gave an outcome.
        """
        if "task_outcome" in info:
            outcome, known = float(info["task_outcome"]), True
        elif truncated and timeout_outcome is not None:
            outcome, known = float(timeout_outcome), True
            info["task_outcome"] = outcome
        elif self.config.reward == "additive":
            outcome, known = float(final_reward), False
        else:
            raise MissingTaskOutcomeError(
                f"reward={self.config.reward!r} needs info['task_outcome'] on the final step; "
                "this env gives none (use reward='additive' for an arbitrary env)"
            )
        acts = self.targets(actions)
        score = score_episode(
            self.features(observations),
            acts,
            config=self.config,
            surrogate=self.surrogate,
            rng=self.rng,
            task_outcome=outcome,
            final_reward=final_reward,
            entropy=self.entropy(acts),
        )
        if "is_success" not in info and known:
            info["is_success"] = outcome > 0
        info["sadrl"] = score.as_info()
        return info["sadrl"]


def _validate_unused(info: dict[str, Any]) -> None:
    if "sadrl" in info:
        raise RuntimeError("info['sadrl'] is set by the env itself; the wrapper would overwrite it")


class SurrogateDeception(gym.Wrapper):
    """Replace each episode's terminal reward with SAD-RL's surrogate-penalised reward.

    After every episode (terminated or truncated) a fresh surrogate is fitted on a
    seeded random train part of the episode's ``(s_t, a_t)`` pairs and scored on the
    held-out rest (equation 2). The final reward becomes equation 1
    (``reward="paper"``, needs ``info["task_outcome"]`` and a horizon H), its variant
    with the time factor on the task term only (``reward="task-timed"``,
    ``(1 - lam) * R_task * (H - T) + lam * (1 - 2A) * H``), or ``r_T - lam * A``
    (``reward="additive"``, any env). All other rewards pass through.

    Args:
        env: the environment to wrap.
        lam: deception weight λ, in [0, 1] for ``"paper"`` and ``"task-timed"``, >= 0
            for ``"additive"``.
        surrogate: a preset name (see :data:`sadrl.surrogates.PRESETS`), any
            scikit-learn-style estimator (cloned fresh for every fit), or None for the
            paper's default for the action space.
        reward: ``"paper"`` (equation 1), ``"task-timed"`` or ``"additive"``.
        epsilon: tolerance of equation 2 for continuous actions.
        val_fraction: share of an episode's pairs held out for validation.
        horizon: H; defaults to ``env.spec.max_episode_steps``.
        seed: seed of the split and surrogate random stream; ``reset(seed=s)`` reseeds it.
    """

    def __init__(
        self,
        env: gym.Env,
        lam: float,
        surrogate: str | Surrogate | None = None,
        reward: RewardKind = "paper",
        epsilon: float = 0.5,
        val_fraction: float = 0.3,
        horizon: int | None = None,
        seed: int | None = None,
    ) -> None:
        super().__init__(env)
        if horizon is None and env.spec is not None:
            horizon = env.spec.max_episode_steps
        self.scorer = EpisodeScorer(
            env.observation_space,
            env.action_space,
            lam=lam,
            surrogate=surrogate,
            reward=reward,
            epsilon=epsilon,
            val_fraction=val_fraction,
            horizon=horizon,
            seed=seed,
        )
        self._timeout_outcome = getattr(env.unwrapped, "timeout_outcome", None)
        self._observations: list[Any] = []
        self._actions: list[Any] = []
        self._last_obs: Any = None
        self._return = 0.0
        self._env_return = 0.0

    @property
    def lam(self) -> float:
        """The deception weight λ."""
        return self.scorer.config.lam

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Reset the env and the episode buffer; a seed also reseeds the surrogate stream."""
        obs, info = self.env.reset(seed=seed, options=options)
        if seed is not None:
            self.scorer.reseed(seed)
        self._observations.clear()
        self._actions.clear()
        self._last_obs = obs
        self._return = self._env_return = 0.0
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """Step the env; on the episode's last step, score it and replace the reward."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._observations.append(self._last_obs)
        self._actions.append(action)
        self._last_obs = obs
        self._env_return += float(reward)
        if terminated or truncated:
            _validate_unused(info)
            figures = self.scorer.finish(
                self._observations,
                self._actions,
                final_reward=float(reward),
                info=info,
                truncated=bool(truncated and not terminated),
                timeout_outcome=self._timeout_outcome,
            )
            reward = figures["terminal_reward"]
            figures["env_return"] = self._env_return
            figures["episode_return"] = self._return + float(reward)
        self._return += float(reward)
        return obs, reward, terminated, truncated, info


def _horizon_of(venv: VecEnv) -> int | None:
    """H of a VecEnv: its own ``max_steps``-style attribute or its sub-envs' spec."""
    for name in ("max_episode_steps", "spec"):
        try:
            value = venv.get_attr(name, indices=[0])[0]
        except (AttributeError, IndexError, KeyError):
            continue
        steps = getattr(value, "max_episode_steps", value)
        if isinstance(steps, (int, np.integer)) and not isinstance(steps, bool):
            return int(steps)
    return None


class SurrogateDeceptionVecEnv(VecEnvWrapper):
    """:class:`SurrogateDeception` for a whole SB3 VecEnv, with the same scorer.

    Buffers are per sub-env arrays written in one vectorised call per step; episodes are
    scored when a sub-env reports done (SB3 auto-resets, so the observation returned
    with ``done`` already starts the next episode). Arguments as for the single form.
    """

    def __init__(
        self,
        venv: VecEnv,
        lam: float,
        surrogate: str | Surrogate | None = None,
        reward: RewardKind = "paper",
        epsilon: float = 0.5,
        val_fraction: float = 0.3,
        horizon: int | None = None,
        seed: int | None = None,
    ) -> None:
        super().__init__(venv)
        self.scorer = EpisodeScorer(
            venv.observation_space,
            venv.action_space,
            lam=lam,
            surrogate=surrogate,
            reward=reward,
            epsilon=epsilon,
            val_fraction=val_fraction,
            horizon=_horizon_of(venv) if horizon is None else horizon,
            seed=seed,
        )
        try:
            self._timeout_outcome = venv.get_attr("timeout_outcome", indices=[0])[0]
        except (AttributeError, IndexError, KeyError):
            self._timeout_outcome = None
        n = self.num_envs
        self._rows = np.arange(n)
        self._length = np.zeros(n, dtype=np.int64)
        self._return = np.zeros(n)
        self._env_return = np.zeros(n)
        self._obs_buf: np.ndarray | None = None
        self._act_buf: np.ndarray | None = None
        self._last_obs: np.ndarray | None = None
        self._actions: np.ndarray | None = None

    def seed(self, seed: int | None = None) -> Any:
        """Seed the sub-envs and the surrogate stream."""
        if seed is not None:
            self.scorer.reseed(seed)
        return self.venv.seed(seed)

    def reset(self) -> Any:
        """Reset every sub-env and drop any partial episodes."""
        obs = self.venv.reset()
        self._last_obs = np.asarray(obs)
        self._length[:] = 0
        self._return[:] = 0.0
        self._env_return[:] = 0.0
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Remember the actions (they are the episode's a_t) and pass them on."""
        self._actions = np.asarray(actions)
        self.venv.step_async(actions)

    def _append(self, obs: np.ndarray, actions: np.ndarray) -> None:
        if self._obs_buf is None or self._length.max() >= self._obs_buf.shape[1]:
            cap = 64 if self._obs_buf is None else 2 * self._obs_buf.shape[1]
            new_obs = np.zeros((self.num_envs, cap, *obs.shape[1:]), dtype=np.float32)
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
        self._last_obs = np.asarray(obs)
        rewards = np.asarray(rewards, dtype=np.float32).copy()
        self._env_return += rewards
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
            rewards[i] = figures["terminal_reward"]
            figures["env_return"] = float(self._env_return[i])
            figures["episode_return"] = float(self._return[i]) + figures["terminal_reward"]
            self._length[i] = 0
            self._return[i] = 0.0
            self._env_return[i] = 0.0
        self._return += np.where(dones, 0.0, rewards)
        return obs, rewards, dones, infos
