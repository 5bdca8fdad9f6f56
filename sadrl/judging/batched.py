"""The judge's plays on an env's own batched form: every episode of a play at once, one
arena per episode, one policy call per step for all of them.

The batched envs replay the single env arena by arena (arena i of
``NativeVecEnv(n, seed=[s_0..s_n-1])`` plays ``env.reset(seed=s_i)`` under the same
actions), and each finished episode is scored by the same scorer, reseeded as the single
env's wrapper reseeds it at ``reset(seed=s_i)`` — so a deterministic policy's play is the
single env's, episode for episode (returns summed from the batched env's float32
rewards: SaM's fractional returns agree to float32 precision). Used only where that
holds: an env made by ``gym.make`` of an id with a batched form
(:data:`sadrl.envs.NATIVE_VEC_ENVS`), with no wrapper of its own and no learning
opponent (those share what they learn across arenas), and a policy that acts on a
batch (SB3 models).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from sadrl.deception import DeceptionConfig
from sadrl.envs import NATIVE_VEC_ENVS
from sadrl.runtime.evaluation import PairLog
from sadrl.wrappers.env import EpisodeScorer
from sadrl.wrappers.recording import EpisodeRecorder

__all__ = ["batched_form", "play_batched"]

#: the wrappers ``gym.make`` adds, which change nothing the judge sees
_PLAIN_WRAPPERS = frozenset({"TimeLimit", "OrderEnforcing", "PassiveEnvChecker"})


def batched_form(env: gym.Env) -> Callable[[Sequence[int]], Any] | None:
    """A maker of ``env``'s batched form seeded per arena, or None where a batched play
    would not replay ``env`` (see the module docstring)."""
    spec = env.spec
    if spec is None or spec.id not in NATIVE_VEC_ENVS:
        return None
    inner: Any = env
    while isinstance(inner, gym.Wrapper):
        if type(inner).__name__ not in _PLAIN_WRAPPERS:
            return None
        inner = inner.env
    from sadrl.adversaries.learning import learns

    kwargs = dict(spec.kwargs)
    if "opponent" in kwargs or learns(spec.id, kwargs):
        return None
    module, name = NATIVE_VEC_ENVS[spec.id].split(":")
    cls = getattr(importlib.import_module(module), name)
    own = getattr(env.unwrapped, "max_episode_steps", None)
    if spec.max_episode_steps is not None and spec.max_episode_steps != own:
        return None

    def make(seeds: Sequence[int]) -> Any:
        return cls(len(seeds), seed=[int(s) for s in seeds], **kwargs)

    return make


def play_batched(
    act: Callable[[np.ndarray], Any],
    env: gym.Env,
    make: Callable[[Sequence[int]], Any],
    seeds: Sequence[int],
    *,
    scorer_seed: int = 0,
    epsilon: float = 0.5,
    progress: Callable[[int], None] | None = None,
) -> tuple[Any, PairLog, list[dict[str, Any]] | None]:
    """Play ``act`` (a batch of observations -> their actions) on one episode per seed
    at once; returns what :func:`~sadrl.judging.play.play` records: the episode rows, the
    pairs and, for an env with candidate goals, the traces."""
    seeds = [int(s) for s in seeds]
    venv = make(seeds)
    config = DeceptionConfig(lam=0.0, reward="additive", epsilon=epsilon)
    limits = [env.spec.max_episode_steps if env.spec else None, venv.max_episode_steps]
    scorer = EpisodeScorer(
        env.observation_space, env.action_space, config, limits=limits, seed=scorer_seed
    )
    n = len(seeds)
    obs = venv.reset()
    goals = getattr(env.unwrapped, "candidates", None) is not None
    traces = (
        [
            {"obs": [obs[i]], "reset_info": dict(venv.reset_infos[i]), "new_obstacles": []}
            for i in range(n)
        ]
        if goals
        else None
    )
    seen_obs: list[list[Any]] = [[] for _ in range(n)]
    seen_act: list[list[Any]] = [[] for _ in range(n)]
    returns = [[] for _ in range(n)]
    finals: list[dict[str, Any] | None] = [None] * n
    pairs = PairLog()
    active = np.ones(n, dtype=bool)
    t = 0
    while active.any():
        actions = np.asarray(act(obs))
        executed = np.asarray(scorer.executed(actions))
        rows = np.flatnonzero(active)
        pairs.add(rows, np.full(len(rows), t), obs[rows], executed[rows])
        new_obs, rewards, dones, infos = venv.step(actions)
        for i in rows.tolist():
            seen_obs[i].append(obs[i])
            seen_act[i].append(executed[i])
            returns[i].append(float(rewards[i]))
            end = infos[i]["terminal_observation"] if dones[i] else new_obs[i]
            if traces is not None:
                traces[i]["obs"].append(end)
                traces[i]["new_obstacles"].append(infos[i].get("new_obstacles", ()))
            if dones[i]:
                finals[i] = _score(
                    scorer, seeds[i], seen_obs[i], seen_act[i], returns[i], infos[i], venv
                )
                active[i] = False
                if progress is not None:
                    progress(1)
        obs = new_obs
        t += 1
    venv.close()
    recorder = EpisodeRecorder(phase="judge")
    for info in finals:
        recorder.add(info)
    frame = recorder.to_frame().assign(episode=range(n), episode_seed=seeds)
    return frame, pairs, traces


def _score(
    scorer: EpisodeScorer,
    seed: int,
    observations: list[Any],
    actions: list[Any],
    rewards: list[float],
    info: dict[str, Any],
    venv: Any,
) -> dict[str, Any]:
    """Score one finished arena as the single env's wrapper would have (its stream
    reseeded at the episode's seed, its returns summed in step order)."""
    info = {k: v for k, v in info.items() if k not in ("terminal_observation",)}
    scorer.reseed(seed)
    figures = scorer.finish(
        observations,
        actions,
        final_reward=rewards[-1],
        info=info,
        truncated=bool(info.get("TimeLimit.truncated", False)),
        timeout_outcome=getattr(venv, "timeout_outcome", None),
    )
    total = 0.0
    for r in rewards[:-1]:
        total += r
    figures["env_return"] = total + rewards[-1]
    figures["episode_return"] = total + figures["terminal_reward"]
    return info
