"""SurrogateDeceptionVectorEnv: the SAD-RL wrapper for a ``gymnasium.vector.VectorEnv``.

Each sub-env's ``(s_t, a_t)`` pairs are buffered while its episode runs; when it ends the
episode goes to the one :class:`~sadrl.wrappers.EpisodeScorer` shared by all sub-envs
(as :class:`~sadrl.wrappers.SurrogateDeceptionVecEnv` does), its reward is replaced and
its figures land in ``infos["sadrl"]`` (a dict of arrays of length ``num_envs``, with the
``infos["_sadrl"]`` mask, as Gymnasium's ``RecordEpisodeStatistics`` does). They come on
the step that ends the episode in every autoreset mode; with ``SAME_STEP`` that is the
step whose ``infos["final_info"]`` holds the env's final info.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv, VectorWrapper
from gymnasium.vector.utils import iterate

from sadrl.deception import DeceptionConfig
from sadrl.errors import InvalidParameterError, ResetNeededError
from sadrl.objectives import step_objective
from sadrl.wrappers.env import (
    EpisodeScorer,
    ModePolicy,
    _check_declared_outcome,
    _copy,
    _validate_unused,
    as_config,
)

__all__ = ["SurrogateDeceptionVectorEnv"]


def _first_attr(env: VectorEnv, name: str) -> Any:
    """Sub-env 0's attribute ``name`` (through its wrappers), or None where it has none."""
    try:
        return env.get_attr(name)[0]
    except (AttributeError, IndexError, KeyError):
        return None


def _step_limits(env: VectorEnv) -> list[int | None]:
    """Every step limit that can end a sub-env's episode: its own ``max_episode_steps``,
    its registered spec, and the spec of the vector env (``gymnasium.make_vec``)."""
    limits: list[int | None] = []
    for value in (_first_attr(env, "max_episode_steps"), _first_attr(env, "spec"), env.spec):
        steps = getattr(value, "max_episode_steps", value)
        if isinstance(steps, (int, np.integer)) and not isinstance(steps, bool):
            limits.append(int(steps))
    return limits


def _unbatch(infos: dict[str, Any], i: int) -> dict[str, Any]:
    """Sub-env ``i``'s info out of a vector info dict (``key`` arrays with ``_key`` masks)."""
    out: dict[str, Any] = {}
    for key, value in infos.items():
        mask = infos.get(f"_{key}")
        if mask is not None and mask[i]:
            out[key] = _unbatch(value, i) if isinstance(value, dict) else value[i]
    return out


def _put(infos: dict[str, Any], key: str, i: int, value: Any, n: int) -> None:
    """Set sub-env ``i``'s ``infos[key]`` and its ``_key`` mask (arrays of length ``n``)."""
    if key not in infos:
        infos[key] = np.zeros(n, dtype=np.asarray(value).dtype)
        infos[f"_{key}"] = np.zeros(n, dtype=np.bool_)
    infos[key][i] = value
    infos[f"_{key}"][i] = True


def _batch(figures: dict[int, dict[str, Any]], n: int) -> dict[str, np.ndarray]:
    """The finished episodes' figures as arrays of length ``n`` (None-valued ones as objects)."""
    out: dict[str, np.ndarray] = {}
    for key in next(iter(figures.values())):
        values = [fig[key] for fig in figures.values()]
        if any(v is None for v in values):
            array = np.full(n, None, dtype=object)
        else:
            array = np.zeros(n, dtype=np.asarray(values).dtype)
        for i, fig in figures.items():
            array[i] = fig[key]
        out[key] = array
    return out


class SurrogateDeceptionVectorEnv(VectorWrapper):
    """:class:`~sadrl.wrappers.SurrogateDeception` for a Gymnasium vector env.

    Arguments after ``env`` are those of the single form; the scorer is built on
    ``env.single_observation_space`` and ``env.single_action_space``, and the horizon
    defaults to the sub-envs' step limit. The autoreset mode is read from
    ``env.metadata["autoreset_mode"]`` (default ``NEXT_STEP``, as Gymnasium assumes):

    * ``NEXT_STEP``: the step after a sub-env's last step resets it (its action is
      ignored, reward 0); it records no pair, and the returned observation starts the
      next episode.
    * ``SAME_STEP``: the env's final info is read from ``infos["final_info"]``; the
      observation returned with the done flag starts the next episode.
    * ``DISABLED``: ``reset(options={"reset_mask": mask})`` starts the masked sub-envs'
      new episodes; stepping a finished sub-env before that is a
      :class:`ResetNeededError` (Gymnasium's own envs refuse it too, by assertion).

    ``infos["sadrl"][key][i]`` is sub-env ``i``'s ``info["sadrl"][key]`` of the single
    form, set where ``infos["_sadrl"][i]``; ``is_success`` (and ``task_outcome`` at a
    time-out) are added to sub-env ``i``'s info as the single form does. A reset drops
    the reset sub-envs' unfinished episodes; ``reset(seed=s)`` (or a list whose first
    seed is ``s``) reseeds the scorer with ``s``, so the same seed gives the same scores.
    """

    def __init__(
        self,
        env: VectorEnv,
        config: DeceptionConfig | float | None = None,
        *,
        seed: int | None = None,
        **options: Any,
    ) -> None:
        config = as_config(config, options)
        if not isinstance(env, VectorEnv):
            raise InvalidParameterError(
                f"SurrogateDeceptionVectorEnv wraps a gymnasium.vector.VectorEnv, got "
                f"{type(env).__name__}; use SurrogateDeception for a single env and "
                "SurrogateDeceptionVecEnv for a Stable-Baselines3 VecEnv"
            )
        super().__init__(env)
        mode = env.metadata.get("autoreset_mode", AutoresetMode.NEXT_STEP)
        try:
            self.autoreset_mode = AutoresetMode(mode)
        except ValueError:
            raise InvalidParameterError(f"unknown autoreset mode {mode!r}") from None
        _check_declared_outcome(_first_attr(env, "reports_task_outcome"), config.reward)
        self.scorer = EpisodeScorer(
            env.single_observation_space,
            env.single_action_space,
            config,
            limits=_step_limits(env),
            seed=seed,
        )
        self._timeout_outcome = _first_attr(env, "timeout_outcome")
        n = self.num_envs
        #: the per-step payment of a goal objective (ambiguity, exaggeration), or None
        self.goals = step_objective(
            self.scorer.config,
            _first_attr(env, "metadata") or {},
            _first_attr(env, "params"),
            n_envs=n,
        )
        self._observations: list[list[Any]] = [[] for _ in range(n)]
        self._actions: list[list[Any]] = [[] for _ in range(n)]
        # the observation sub-env i's next action is chosen from; None: no episode running
        self._last_obs: list[Any] = [None] * n
        self._return = np.zeros(n)
        self._env_return = np.zeros(n)
        self._resetting = np.zeros(n, dtype=np.bool_)  # NEXT_STEP: the next step resets

    @property
    def lam(self) -> float:
        """The deception weight λ in use (``lam``, or where adaptive λ has moved it)."""
        return self.scorer.lam

    def set_mode_policy(self, policy: ModePolicy | None) -> None:
        """The policy's mode, for ``score_on="mode"`` (:meth:`EpisodeScorer.set_mode_policy`)."""
        self.scorer.set_mode_policy(policy)

    def _start(self, i: int, obs: Any, infos: dict[str, Any] | None = None) -> None:
        """Begin sub-env ``i``'s episode at ``obs`` (None: it waits for a reset); ``infos``:
        the vector info dict that holds its reset info."""
        self._observations[i].clear()
        self._actions[i].clear()
        self._last_obs[i] = None if obs is None else _copy(obs)
        self._return[i] = self._env_return[i] = 0.0
        if self.goals is not None and obs is not None:
            self.goals.start(i, obs, _unbatch(infos or {}, i))

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Reset the sub-envs (those of ``options["reset_mask"]``, or all) and their buffers;
        a seed reseeds the scorer with sub-env 0's seed."""
        mask = None if options is None else options.get("reset_mask")
        obs, infos = self.env.reset(seed=seed, options=options)
        first = seed[0] if isinstance(seed, (list, tuple)) and seed else seed
        if isinstance(first, (int, np.integer)) and not isinstance(first, bool):
            self.scorer.reseed(int(first))
        mask = np.ones(self.num_envs, np.bool_) if mask is None else np.asarray(mask, np.bool_)
        for i, ob in enumerate(iterate(self.env.observation_space, obs)):
            if mask[i]:
                self._start(i, ob, infos)
                self._resetting[i] = False
        return obs, infos

    def step(self, actions: Any) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step all sub-envs; score the episodes that just ended and replace their rewards."""
        waiting = [i for i, o in enumerate(self._last_obs) if o is None and not self._resetting[i]]
        if waiting:
            raise ResetNeededError(
                f"sub-envs {waiting} need a reset: call reset() before step(), and with "
                "autoreset_mode=DISABLED reset(options={'reset_mask': ...}) after an episode ends"
            )
        executed = [self.scorer.executed(a) for a in iterate(self.env.action_space, actions)]
        obs, rewards, terminations, truncations, infos = self.env.step(actions)
        rewards = np.array(rewards, dtype=np.float64)
        same_step = self.autoreset_mode == AutoresetMode.SAME_STEP
        n, figures = self.num_envs, {}
        for i, ob in enumerate(iterate(self.env.observation_space, obs)):
            if self._resetting[i]:  # NEXT_STEP's reset step: no pair, a new episode
                self._resetting[i] = False
                self._start(i, ob, infos)
                continue
            self._observations[i].append(self._last_obs[i])
            self._actions[i].append(executed[i])
            self._env_return[i] += rewards[i]
            done = bool(terminations[i] or truncations[i])
            holder = infos.get("final_info", {}) if same_step and done else infos
            info = _unbatch(holder, i)
            paid = 0.0
            if self.goals is not None:
                seen = infos["final_obs"][i] if same_step and done else ob
                paid = self.goals.step(i, seen, info)
            if not done:
                rewards[i] += paid
                self._last_obs[i] = _copy(ob)
                self._return[i] += rewards[i]
                continue
            _validate_unused(infos)
            _validate_unused(info)
            known = set(info)
            fig = self.scorer.finish(
                self._observations[i],
                self._actions[i],
                final_reward=float(rewards[i]),
                info=info,
                truncated=bool(truncations[i] and not terminations[i]),
                timeout_outcome=self._timeout_outcome,
            )
            rewards[i] = fig["terminal_reward"] + paid
            fig["env_return"] = float(self._env_return[i])
            fig["episode_return"] = float(self._return[i]) + rewards[i]
            if self.goals is not None:
                fig |= self.goals.finish(i)
            figures[i] = fig
            for key in set(info) - known - {"sadrl"}:  # is_success, a time-out's outcome
                _put(holder, key, i, info[key], n)
            self._start(i, ob if same_step else None, infos)
            self._resetting[i] = self.autoreset_mode == AutoresetMode.NEXT_STEP
        if figures:
            infos["sadrl"] = _batch(figures, n)
            infos["_sadrl"] = np.isin(np.arange(n), list(figures))
        return obs, rewards, terminations, truncations, infos
