"""Play a policy on seeded episodes through the SAD-RL scorer, recording its pairs.

Episode k of a play starts from ``env.reset(seed=seed + k)``, so two policies played
with one seed meet the same start states. The env is wrapped in
:class:`~sadrl.SurrogateDeception` with λ = 0 (``reward="additive"``: the env's
rewards are untouched), so every episode also carries the paper's per-episode
surrogate deception (equation 2) and the action entropy, as training would see them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd

from sadrl.errors import InvalidParameterError
from sadrl.judging.batched import batched_form, play_batched
from sadrl.runtime.evaluation import PairLog
from sadrl.wrappers.env import SurrogateDeception
from sadrl.wrappers.recording import EpisodeRecorder

__all__ = ["MAX_EPISODE_STEPS", "Played", "play"]

#: An episode that runs longer than this is an error (an env without a step limit).
MAX_EPISODE_STEPS = 1_000_000


@dataclass
class Played:
    """One play's episodes (one row each, :class:`~sadrl.EpisodeRecorder`'s columns)
    and its (observation, action) pairs."""

    episodes: pd.DataFrame
    pairs: PairLog
    #: per episode, for an env that declares candidate goals (``env.candidates``): its
    #: observations (the final one too), reset info and each step's ``new_obstacles``
    traces: list[dict[str, Any]] | None = None


def _clipped(space: gym.Space, action: Any) -> np.ndarray:
    action = np.asarray(action)
    low = getattr(space, "low", None)
    return action if low is None else np.clip(action, low, space.high)


def play(
    act: Callable[[np.ndarray], Any],
    env: gym.Env,
    seeds: range,
    *,
    scorer_seed: int = 0,
    record: bool = True,
    epsilon: float = 0.5,
    progress: Callable[[int], None] | None = None,
    batch: Callable[[np.ndarray], Any] | None = None,
) -> Played:
    """Play ``act`` (one observation -> one action) on one episode per seed.

    With ``batch`` (a batch of observations -> their actions) and an env whose batched
    form replays it (:func:`~sadrl.judging.batched.batched_form`), every episode is
    played at once instead, with the same episodes and scores.

    ``env`` is wrapped here (λ = 0, additive: rewards pass through) and its surrogate
    stream seeded with ``scorer_seed``; ``record=False`` skips the pairs (warm-up
    episodes); on an env with candidate goals the episodes' traces are kept too.
    ``progress`` is called with 1 after each episode.
    """
    make = batched_form(env) if (batch is not None and record) else None
    if make is not None:
        frame, pairs, traces = play_batched(
            batch,
            env,
            make,
            list(seeds),
            scorer_seed=scorer_seed,
            epsilon=epsilon,
            progress=progress,
        )
        return Played(frame, pairs, traces)
    wrapped = SurrogateDeception(env, lam=0.0, reward="additive", epsilon=epsilon, seed=scorer_seed)
    recorder = EpisodeRecorder(phase="judge")
    pairs = PairLog()
    traces: list[dict[str, Any]] | None = None
    for k, seed in enumerate(seeds):
        obs, reset_info = wrapped.reset(seed=int(seed))
        trace = None
        if record and getattr(env.unwrapped, "candidates", None) is not None:
            trace = {"obs": [obs], "reset_info": reset_info, "new_obstacles": []}
            traces = [] if traces is None else traces
            traces.append(trace)
        t = 0
        while True:
            action = act(obs)
            if record:
                pairs.add([k], [t], obs, _clipped(env.action_space, action))
            obs, _, terminated, truncated, info = wrapped.step(action)
            if trace is not None:
                trace["obs"].append(obs)
                trace["new_obstacles"].append(info.get("new_obstacles", ()))
            t += 1
            if terminated or truncated:
                break
            if t >= MAX_EPISODE_STEPS:
                raise InvalidParameterError(
                    f"an episode ran {t} steps without ending: give the env a step limit "
                    "(gymnasium.wrappers.TimeLimit)"
                )
        recorder.add(info)
        if progress is not None:
            progress(1)
    frame = recorder.to_frame().assign(episode=range(len(seeds)), episode_seed=list(seeds))
    return Played(frame, pairs, traces)
