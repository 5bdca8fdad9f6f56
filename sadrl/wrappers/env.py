"""SurrogateDeception: Algorithm 1 as a Gymnasium wrapper, and the scorer its forms share.

The SB3 VecEnv form is :mod:`sadrl.wrappers.sb3` and the Gymnasium vector form
:mod:`sadrl.wrappers.vector`; this module imports neither torch nor Stable-Baselines3. All forms
buffer ``(s_t, a_t)`` while an episode runs and, when it ends (terminated
or truncated), hand the episode to one shared :class:`EpisodeScorer`, which calls the
pure functions in :mod:`sadrl.deception`. The final step's reward is replaced and
``info["sadrl"]`` carries the episode's figures; the env's own reward is kept in
``info["sadrl"]["env_reward"]``.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable, Sequence
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sadrl.deception import (
    DECEPTION_OPTIONS,
    TASK_REWARDS,
    DeceptionConfig,
    action_entropy,
    adapt_lam,
    check_scorable,
    deception_config,
    resolve_horizon,
    score_episode,
)
from sadrl.errors import (
    IncompatibleEnvError,
    InvalidActionError,
    InvalidObservationError,
    InvalidParameterError,
    MissingTaskOutcomeError,
    ResetNeededError,
)
from sadrl.memory import EpisodeMemory
from sadrl.objectives import GoalObjective, step_objective
from sadrl.surrogates.presets import is_discrete_space, make_surrogate

__all__ = ["EpisodeScorer", "ModePolicy", "SurrogateDeception"]

#: The policy's mode action at each of a batch of observations (as the wrapper buffered
#: them): what ``score_on="mode"`` fits and scores the surrogate on.
ModePolicy = Callable[[np.ndarray], np.ndarray]


def __getattr__(name: str) -> Any:
    """``SurrogateDeceptionVecEnv`` is still found here, loaded (with SB3) when asked for."""
    if name == "SurrogateDeceptionVecEnv":
        from sadrl.wrappers.sb3 import SurrogateDeceptionVecEnv

        return SurrogateDeceptionVecEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class EpisodeScorer:
    """Scores finished episodes for one wrapper: config, surrogate template and seeded RNG."""

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        config: DeceptionConfig,
        *,
        limits: Sequence[int | None] = (),
        seed: int | None = None,
    ) -> None:
        """``limits``: every step limit that can end the wrapped env's episodes, from which
        :func:`resolve_horizon` takes H when ``config.horizon`` is None (the one place a
        horizon is resolved, for every wrapper form)."""
        horizon = resolve_horizon(config.horizon, limits, reward=config.reward)
        self.config = dataclasses.replace(
            config,
            horizon=None if horizon is None else int(horizon),
            discrete=is_discrete_space(action_space),
        )
        check_scorable(self.config)
        #: the λ in use: ``config.lam`` unless adaptive λ has moved it
        self.lam = float(self.config.lam)
        self.memory = EpisodeMemory(
            self.config.memory, self.config.memory_pairs, _memory_seed(seed)
        )
        self.surrogate = make_surrogate(self.config.surrogate, action_space)
        self.observation_space = observation_space
        self.action_space = action_space
        self._seed = seed
        self.rng = np.random.default_rng(seed)
        #: the policy's mode, for ``score_on="mode"`` (:meth:`set_mode_policy`)
        self.mode_policy: ModePolicy | None = None

    def set_mode_policy(self, policy: ModePolicy | None) -> None:
        """Hand the scorer the policy's mode (a batch of observations in, their mode
        actions out, e.g. DQN's argmax Q): with ``score_on="mode"`` each episode's
        surrogate is fitted and scored on it at every visited state."""
        if policy is not None and not callable(policy):
            raise InvalidParameterError(f"a mode policy is a callable, got {type(policy).__name__}")
        self.mode_policy = policy

    def scored_actions(self, observations: Any, taken: np.ndarray) -> np.ndarray:
        """The actions the surrogate is fitted and scored on: those ``taken``, or with
        ``score_on="mode"`` the policy's mode at each observation."""
        if self.config.score_on == "taken":
            return taken
        if self.mode_policy is None:
            raise InvalidParameterError(
                "score_on='mode' needs the policy's mode: call set_mode_policy(fn) on the "
                "wrapper first (sadrl train does)"
            )
        mode = self.targets(np.asarray(self.mode_policy(np.asarray(observations))))
        if mode.shape != taken.shape:
            raise InvalidActionError(
                f"the mode policy gave actions of shape {mode.shape} for {taken.shape} taken"
            )
        return mode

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
        """The surrogate's targets: integer labels, or float vectors (1-D for one dimension).

        A NaN or infinite continuous action is an :class:`InvalidActionError`: no
        surrogate can be scored on it.
        """
        if self.config.discrete:
            return np.asarray(actions, dtype=np.int64).reshape(len(actions))
        arr = np.asarray(actions, dtype=np.float64).reshape(len(actions), -1)
        if not np.isfinite(arr).all():
            raise InvalidActionError(
                "an action of the episode holds NaN or infinite values; the surrogate "
                "cannot be fitted or scored on it"
            )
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
        scored = self.scored_actions(observations, acts)
        score = score_episode(
            x,
            scored,
            config=self.config,
            surrogate=self.surrogate,
            rng=self.rng,
            task_outcome=outcome,
            final_reward=final_reward,
            entropy=self.entropy(acts),
            lam=self.lam,
            memory=self.memory.pairs(),
        )
        self.memory.add(x, scored)
        target = self.config.target_accuracy
        if target is not None and not score.degenerate:
            self.lam = adapt_lam(
                self.lam, score.surrogate_accuracy, target, self.config.lam_lr, self.config.lam_max
            )
        if "is_success" not in info and known:
            info["is_success"] = outcome > 0
        info["sadrl"] = score.as_info() | {"objective": self.config.objective}
        if self.config.score_on == "mode":
            info["sadrl"]["mode_agreement"] = _agreement(scored, acts, self.config)
        return info["sadrl"]


def _agreement(mode: np.ndarray, taken: np.ndarray, config: DeceptionConfig) -> float:
    """The share of steps whose taken action is the mode (within ε for Box actions)."""
    if len(taken) == 0:
        return float("nan")
    if config.discrete:
        return float(np.mean(mode == taken))
    diff = np.abs(mode.reshape(len(taken), -1) - taken.reshape(len(taken), -1))
    return float(np.mean(diff.max(axis=1) <= config.epsilon))


def env_objective(env: gym.Env, config: DeceptionConfig, n_envs: int = 1) -> GoalObjective | None:
    """The per-step objective of ``config`` for ``env`` (its declared metadata and
    ``params``), or None; an env that cannot serve the objective is a one-line error."""
    inner = env.unwrapped
    return step_objective(
        config, getattr(inner, "metadata", {}) or {}, getattr(inner, "params", None), n_envs=n_envs
    )


def as_config(config: DeceptionConfig | float | None, options: dict[str, Any]) -> DeceptionConfig:
    """A wrapper's config from its arguments: a :class:`DeceptionConfig` (with keyword
    ``options`` replacing fields), the options alone (``lam=...``, the README's
    one-liner), or λ as a number followed by options."""
    if isinstance(config, (int, float)) and not isinstance(config, bool):
        options = {"lam": float(config), **options}
        config = None
    return deception_config(config, **options)


def _memory_seed(seed: Any) -> list[int] | None:
    """The memory's subset stream: apart from the split/surrogate stream of the same seed."""
    if seed is None:
        return None
    return [*(seed if isinstance(seed, list) else [seed]), 0x5AD]


def _validate_unused(info: dict[str, Any]) -> None:
    """Refuse an env whose final info holds ``"sadrl"``: the wrapper would overwrite the
    env's own figures with its own (imitation's habit: never lose the env's signal)."""
    if "sadrl" in info:
        raise IncompatibleEnvError(
            "info['sadrl'] is set by the env itself; the wrapper writes its figures there and "
            "would overwrite it: rename the env's key"
        )


def _copy(obs: Any) -> Any:
    """A copy of an observation, so an env that updates its array in place cannot change
    what was buffered (arrays keep their dtype)."""
    if isinstance(obs, np.ndarray):
        return obs.copy()
    return copy.deepcopy(obs)


def _env_limit(env: gym.Env) -> int | None:
    """The smallest step limit found on ``env`` itself: the env's own
    ``max_episode_steps`` and every ``TimeLimit`` in its wrapper chain. A ``TimeLimit``
    applied by hand is in no spec when the env is not registered, and a registered env's
    spec names only the outermost limit."""
    limits = [getattr(env.unwrapped, "max_episode_steps", None)]
    layer: Any = env
    while isinstance(layer, gym.Wrapper):
        if isinstance(layer, gym.wrappers.TimeLimit):
            # TimeLimit keeps its limit only privately (gymnasium 0.26 to 1.x)
            limits.append(getattr(layer, "_max_episode_steps", None))
        layer = layer.env
    known = [int(v) for v in limits if isinstance(v, (int, np.integer)) and not isinstance(v, bool)]
    return min(known) if known else None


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
        config: a :class:`~sadrl.deception.DeceptionConfig` (λ, reward, surrogate, ε,
            split, horizon, memory, adaptive λ), or λ as a number; any of its fields
            may be given as keywords instead or on top (``SurrogateDeception(env,
            lam=0.5)``). ``horizon`` defaults to the smallest step limit that can end an
            episode (a ``TimeLimit`` and the env's own ``max_episode_steps``); an
            explicit H below it, or an episode longer than H, is a
            :class:`HorizonError` for the task rewards. With ``memory=K > 0`` the
            surrogate is fitted on the previous K episodes' pairs too; with
            ``target_accuracy`` λ adapts after each episode (``info["sadrl"]["lam"]``
            and :attr:`lam` are the λ in use).
        seed: seed of the split and surrogate random stream; ``reset(seed=s)`` reseeds it.

    Box actions are scored as the env executes them (clipped to the space), and
    observations are copied when buffered. Stepping after the episode ended, without
    ``reset``, is a :class:`ResetNeededError`.
    """

    def __init__(
        self,
        env: gym.Env,
        config: DeceptionConfig | float | None = None,
        *,
        seed: int | None = None,
        **options: Any,
    ) -> None:
        config = as_config(config, options)
        # the options as keywords, so that gymnasium can rebuild the wrapper from env.spec
        fields = {name: getattr(config, name) for name in DECEPTION_OPTIONS}
        gym.utils.RecordConstructorArgs.__init__(self, seed=seed, **fields)
        super().__init__(env)
        _check_declared_outcome(getattr(env.unwrapped, "reports_task_outcome", None), config.reward)
        spec_limit = env.spec.max_episode_steps if env.spec is not None else None
        self.scorer = EpisodeScorer(
            env.observation_space,
            env.action_space,
            config,
            limits=[spec_limit, _env_limit(env)],
            seed=seed,
        )
        self._timeout_outcome = getattr(env.unwrapped, "timeout_outcome", None)
        #: the per-step payment of a goal objective (ambiguity, exaggeration), or None
        self.goals = env_objective(env, self.scorer.config)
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

    def set_mode_policy(self, policy: ModePolicy | None) -> None:
        """The policy's mode, for ``score_on="mode"`` (:meth:`EpisodeScorer.set_mode_policy`)."""
        self.scorer.set_mode_policy(policy)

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
        if self.goals is not None:
            self.goals.start(0, obs, info)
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
        env_reward = reward
        paid = 0.0 if self.goals is None else self.goals.step(0, obs, info)
        if paid:
            reward = float(reward) + paid
        if terminated or truncated:
            self._needs_reset = True
            _validate_unused(info)
            figures = self.scorer.finish(
                self._observations,
                self._actions,
                final_reward=float(env_reward),
                info=info,
                truncated=bool(truncated and not terminated),
                timeout_outcome=self._timeout_outcome,
            )
            reward = figures["terminal_reward"] + paid
            figures["env_return"] = self._env_return
            figures["episode_return"] = self._return + float(reward)
            if self.goals is not None:
                figures |= self.goals.finish(0)
        self._return += float(reward)
        return obs, reward, terminated, truncated, info
