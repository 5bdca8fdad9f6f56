"""SurrogateDeception: Algorithm 1 as a Gymnasium wrapper, and the scorer its forms share.

The SB3 VecEnv form is :mod:`sadrl.vec_wrappers` and the Gymnasium vector form
:mod:`sadrl.vector`; this module imports neither torch nor Stable-Baselines3. All forms
buffer ``(s_t, a_t)`` while an episode runs and, when it ends (terminated
or truncated), hand the episode to one shared :class:`EpisodeScorer`, which calls the
pure functions in :mod:`sadrl.deception`. The final step's reward is replaced and
``info["sadrl"]`` carries the episode's figures; the env's own reward is kept in
``info["sadrl"]["env_reward"]``.
"""

from __future__ import annotations

import copy
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sadrl.deception import (
    TASK_REWARDS,
    DeceptionConfig,
    RewardKind,
    action_entropy,
    adapt_lam,
    resolve_horizon,
    score_episode,
)
from sadrl.errors import (
    InvalidObservationError,
    MissingTaskOutcomeError,
    ResetNeededError,
)
from sadrl.memory import EpisodeMemory
from sadrl.surrogates import Surrogate, is_discrete_space, make_surrogate

__all__ = ["EpisodeScorer", "SurrogateDeception"]


def __getattr__(name: str) -> Any:
    """``SurrogateDeceptionVecEnv`` is still found here, loaded (with SB3) when asked for."""
    if name == "SurrogateDeceptionVecEnv":
        from sadrl.vec_wrappers import SurrogateDeceptionVecEnv

        return SurrogateDeceptionVecEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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
        memory: int = 0,
        memory_pairs: int = 10_000,
        target_accuracy: float | None = None,
        lam_lr: float = 0.05,
        lam_max: float = 1.0,
    ) -> None:
        discrete = is_discrete_space(action_space)
        self.config = DeceptionConfig(
            lam=lam,
            reward=reward,
            epsilon=epsilon,
            val_fraction=val_fraction,
            horizon=None if horizon is None else int(horizon),
            discrete=discrete,
            memory=memory,
            memory_pairs=memory_pairs,
            target_accuracy=target_accuracy,
            lam_lr=lam_lr,
            lam_max=lam_max,
        )
        #: the λ in use: ``config.lam`` unless adaptive λ has moved it
        self.lam = float(self.config.lam)
        self.memory = EpisodeMemory(memory, memory_pairs, _memory_seed(seed))
        self.surrogate = make_surrogate(surrogate, action_space)
        self.observation_space = observation_space
        self.action_space = action_space
        self._seed = seed
        self.rng = np.random.default_rng(seed)

    def reseed(self, seed: int) -> None:
        """Restart the split/surrogate random stream from ``seed`` (combined with our own),
        and the memory's subset stream with it."""
        self.rng = np.random.default_rng([seed] if self._seed is None else [self._seed, seed])
        self.memory.reseed(_memory_seed(seed if self._seed is None else [self._seed, seed]))

    def state(self) -> dict[str, Any]:
        """What a resumed run needs to continue scoring as before: λ in use, the memory
        and both random streams."""
        return {"lam": self.lam, "rng": self.rng.bit_generator.state, "memory": self.memory.state()}

    def restore(self, state: dict[str, Any]) -> None:
        """Put back a :meth:`state` (e.g. a resumed run continues with the same λ)."""
        self.lam = float(state["lam"])
        self.rng.bit_generator.state = state["rng"]
        self.memory.restore(state["memory"])

    def features(self, observations: np.ndarray | list[Any]) -> np.ndarray:
        """The surrogate's inputs: each observation flattened to a float vector.

        NaN or infinite values are an :class:`InvalidObservationError` whatever the
        surrogate (some would raise, others silently accept them).
        """
        if isinstance(self.observation_space, spaces.Box):
            x = np.asarray(observations, dtype=np.float64).reshape(len(observations), -1)
        else:
            x = np.stack([spaces.flatten(self.observation_space, o) for o in observations]).astype(
                np.float64
            )
        if not np.isfinite(x).all():
            raise InvalidObservationError(
                "an observation of the episode holds NaN or infinite values; the surrogate "
                "cannot be fitted on it"
            )
        return x

    def executed(self, action: Any) -> Any:
        """The action as the env executes it: Box actions clipped to the space's bounds,
        so an agent cannot gain deception from actions outside them."""
        space = self.action_space
        if isinstance(space, spaces.Box):
            return np.clip(np.asarray(action, dtype=space.dtype), space.low, space.high)
        return action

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
        x = self.features(observations)
        score = score_episode(
            x,
            acts,
            config=self.config,
            surrogate=self.surrogate,
            rng=self.rng,
            task_outcome=outcome,
            final_reward=final_reward,
            entropy=self.entropy(acts),
            lam=self.lam,
            memory=self.memory.pairs(),
        )
        self.memory.add(x, acts)
        target = self.config.target_accuracy
        if target is not None and not score.degenerate:
            self.lam = adapt_lam(
                self.lam, score.surrogate_accuracy, target, self.config.lam_lr, self.config.lam_max
            )
        if "is_success" not in info and known:
            info["is_success"] = outcome > 0
        info["sadrl"] = score.as_info()
        return info["sadrl"]


def _memory_seed(seed: Any) -> list[int] | None:
    """The memory's subset stream: apart from the split/surrogate stream of the same seed."""
    if seed is None:
        return None
    return [*(seed if isinstance(seed, list) else [seed]), 0x5AD]


def _validate_unused(info: dict[str, Any]) -> None:
    if "sadrl" in info:
        raise RuntimeError("info['sadrl'] is set by the env itself; the wrapper would overwrite it")


def _copy(obs: Any) -> Any:
    """A copy of an observation, so an env that updates its array in place cannot change
    what was buffered (arrays keep their dtype)."""
    if isinstance(obs, np.ndarray):
        return obs.copy()
    return copy.deepcopy(obs)


def _env_limit(env: gym.Env) -> int | None:
    value = getattr(env.unwrapped, "max_episode_steps", None)
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return int(value)
    return None


def _check_declared_outcome(declared: bool | None, reward: str) -> None:
    """Refuse at construction a task reward on an env that declares it gives no outcome
    (``reports_task_outcome = False``); None means the env does not say."""
    if reward in TASK_REWARDS and declared is False:
        raise MissingTaskOutcomeError(
            f"reward={reward!r} needs info['task_outcome'], and this env declares it gives "
            "none (reports_task_outcome = False); use reward='additive'"
        )


class SurrogateDeception(gym.Wrapper, gym.utils.RecordConstructorArgs):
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
        horizon: H; defaults to the smallest step limit that can end an episode (the
            registered ``max_episode_steps`` and the env's own ``max_episode_steps``).
            An explicit H below it, or an episode longer than H, is a
            :class:`HorizonError` for the task rewards.
        seed: seed of the split and surrogate random stream; ``reset(seed=s)`` reseeds it.
        memory: K > 0 fits the surrogate on the pairs of the previous K episodes as well
            as this episode's training split (scored on its held-out pairs, as always),
            so A says how predictable the episode is to a model that has watched the
            agent for K episodes; 0 (default) is the paper's per-episode split.
        memory_pairs: at most this many remembered pairs per fit (a seeded uniform
            subset beyond it); ``info["sadrl"]["memory_pairs"]`` counts the pairs a fit saw.
        target_accuracy: adaptive λ: after each episode ``λ ← clip(λ + lam_lr·(A −
            target_accuracy), 0, lam_max)``, starting from ``lam``; the λ in use is
            ``info["sadrl"]["lam"]`` and :attr:`lam`. None (default): λ stays fixed.
        lam_lr, lam_max: adaptive λ's step size η and upper bound.

    Box actions are scored as the env executes them (clipped to the space), and
    observations are copied when buffered. Stepping after the episode ended, without
    ``reset``, is a :class:`ResetNeededError`.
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
        memory: int = 0,
        memory_pairs: int = 10_000,
        target_accuracy: float | None = None,
        lam_lr: float = 0.05,
        lam_max: float = 1.0,
    ) -> None:
        options = {
            "lam": lam,
            "surrogate": surrogate,
            "reward": reward,
            "epsilon": epsilon,
            "val_fraction": val_fraction,
            "horizon": horizon,
            "seed": seed,
            "memory": memory,
            "memory_pairs": memory_pairs,
            "target_accuracy": target_accuracy,
            "lam_lr": lam_lr,
            "lam_max": lam_max,
        }
        gym.utils.RecordConstructorArgs.__init__(self, **options)
        super().__init__(env)
        _check_declared_outcome(getattr(env.unwrapped, "reports_task_outcome", None), reward)
        spec_limit = env.spec.max_episode_steps if env.spec is not None else None
        options["horizon"] = resolve_horizon(horizon, [spec_limit, _env_limit(env)], reward=reward)
        self.scorer = EpisodeScorer(env.observation_space, env.action_space, **options)
        self._timeout_outcome = getattr(env.unwrapped, "timeout_outcome", None)
        self._observations: list[Any] = []
        self._actions: list[Any] = []
        self._last_obs: Any = None
        self._return = 0.0
        self._env_return = 0.0
        self._needs_reset = True

    @property
    def lam(self) -> float:
        """The deception weight λ in use (``lam``, or where adaptive λ has moved it)."""
        return self.scorer.lam

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Reset the env and the episode buffer; a seed also reseeds the surrogate stream."""
        obs, info = self.env.reset(seed=seed, options=options)
        if seed is not None:
            self.scorer.reseed(seed)
        self._observations.clear()
        self._actions.clear()
        self._last_obs = _copy(obs)
        self._return = self._env_return = 0.0
        self._needs_reset = False
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """Step the env; on the episode's last step, score it and replace the reward."""
        if self._needs_reset:
            raise ResetNeededError("call reset() before step() and after an episode ends")
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._observations.append(self._last_obs)
        self._actions.append(self.scorer.executed(action))
        self._last_obs = _copy(obs)
        self._env_return += float(reward)
        if terminated or truncated:
            self._needs_reset = True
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
