"""``sadrl.judge``: how predictable is this agent, and is that more than its noise?"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sadrl.adversaries.families import FAMILIES, family
from sadrl.errors import IncompatibleSpaceError, InvalidParameterError
from sadrl.judging import declarations
from sadrl.judging.goals import goal_summary, goal_table
from sadrl.judging.measures import (
    bootstrap_mean,
    episode_summary,
    family_accuracies,
    strongest,
    success_of,
)
from sadrl.judging.play import Played, play
from sadrl.judging.policies import JudgedPolicy, NoisyPolicy, as_policy, mixing_level
from sadrl.judging.scorecard import HEADLINES, WAYS, Scorecard

__all__ = ["MIN_EPISODES", "WARMUP_OFFSET", "check_spaces", "judge", "noisy_copy"]

#: Fewer episodes than this leave the families' test split too small to mean anything.
MIN_EPISODES = 10
#: Warm-up episodes an exploiting opponent watches start at seed ``seed + WARMUP_OFFSET``.
WARMUP_OFFSET = 2_000_000


def _make_env(env: gym.Env | str) -> tuple[gym.Env, str]:
    if isinstance(env, str):
        from sadrl.training.factory import check_env_id

        check_env_id(env)
        return gym.make(env), env
    if not isinstance(env, gym.Env):
        raise InvalidParameterError(f"env must be a Gymnasium env or an env id, got {env!r}")
    spec = env.spec
    return env, (spec.id if spec is not None else type(env.unwrapped).__name__)


def _check_positive(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InvalidParameterError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def check_spaces(policy: Any, env: gym.Env) -> None:
    """An SB3 model must act in the env's action space and read its observations (an
    :class:`~sadrl.errors.IncompatibleSpaceError` otherwise; the action space first)."""
    for name in ("action_space", "observation_space"):
        theirs, ours = getattr(policy, name, None), getattr(env, name)
        if isinstance(theirs, spaces.Space) and not _compatible(theirs, ours):
            raise IncompatibleSpaceError(
                f"the model's {name.replace('_', ' ')} is {theirs}, the env's is {ours}"
            )


def _compatible(a: spaces.Space, b: spaces.Space) -> bool:
    if isinstance(a, spaces.Discrete) and isinstance(b, spaces.Discrete):
        return a.n == b.n
    if isinstance(a, spaces.Box) and isinstance(b, spaces.Box):
        return a.shape == b.shape
    return type(a) is type(b) and a.shape == b.shape


def _env_action(space: spaces.Space, action: Any) -> Any:
    """An action as the env expects it: a Python int for Discrete, an array of the
    space's shape and dtype for Box."""
    if isinstance(space, spaces.Discrete):
        return int(np.asarray(action).reshape(-1)[0])
    return np.asarray(action, dtype=space.dtype).reshape(space.shape)


class _Bar:
    """A tqdm bar over the judge's episodes, or nothing."""

    def __init__(self, enabled: bool, total: int) -> None:
        self._bar = None
        if enabled:
            from tqdm.auto import tqdm

            self._bar = tqdm(total=total, desc="judge", unit="episode", leave=False)

    def __call__(self, n: int) -> None:
        if self._bar is not None:
            self._bar.update(n)

    def stage(self, text: str) -> None:
        if self._bar is not None:
            self._bar.set_description(f"judge: {text}")

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def _noise(judged: JudgedPolicy, env: gym.Env, sampled: Played) -> tuple[Any, dict[str, Any]]:
    """The noise level of the noise-matched copy, and what it is."""
    space = env.action_space
    if isinstance(space, spaces.Discrete):
        info: dict[str, Any] = {
            "kind": "random-action probability",
            "description": "the mode, replaced by a uniformly random action with the "
            "probability whose entropy per state equals the policy's mean entropy over the "
            "states its sampled play visited",
        }
        if not judged.stochastic or judged.entropy is None:
            return 0.0, info | {"level": 0.0, "target_entropy": 0.0}
        obs = sampled.pairs.arrays()[0]
        target = float(np.mean(judged.entropy(obs)))
        level = mixing_level(target, int(space.n))
        return level, info | {"level": level, "target_entropy": target}
    std = judged.std if (judged.stochastic and judged.std is not None) else None
    level = np.zeros(space.shape[-1] if space.shape else 1) if std is None else np.asarray(std)
    return level, {
        "kind": "gaussian std",
        "level": [float(v) for v in np.ravel(level)],
        "description": "the mode plus Gaussian noise at the policy's own std, clipped to the "
        "action bounds" + ("" if std is not None else " (no std known: no noise, the mode itself)"),
    }


def _measure(
    played: Played,
    env: gym.Env,
    columns: list[int] | None,
    fams: list[str],
    *,
    epsilon: float,
    seed: int,
) -> dict[str, Any]:
    obs, actions, episode, step = played.pairs.arrays()
    space = env.action_space
    n_actions = int(space.n) if isinstance(space, spaces.Discrete) else None
    summary = episode_summary(played.episodes, seed=seed)
    families = family_accuracies(
        declarations.view_columns(obs, columns),
        actions,
        episode,
        step,
        n_actions=n_actions,
        families=fams,
        epsilon=epsilon,
        seed=seed,
    )
    result: dict[str, Any] = {m: summary[m]["mean"] for m in HEADLINES}
    result["intervals"] = {
        m: [summary[m]["lo"], summary[m]["hi"]] for m in (*HEADLINES, "action_entropy")
    }
    result["action_entropy"] = summary["action_entropy"]["mean"]
    result["families"] = families
    result["strongest"] = strongest(families)
    paths = declarations.goal_paths(env)
    if played.traces and paths is not None:  # an env with candidate goals
        table = goal_table(paths(played.traces, env), seed=seed)
        result["goals"] = goal_summary(table, seed=seed)
    recognise = declarations.recogniser(env)
    if recognise is not None and not played.traces:
        curve = recognise(obs, actions, episode, env)
        result["goal_recognition"] = {
            f"{frac:g}": _renamed(bootstrap_mean(group["accuracy"], seed=seed))
            for frac, group in curve.groupby("fraction", sort=True)
        }
    return result


def _renamed(ci: dict[str, float]) -> dict[str, float]:
    return {"accuracy": ci["mean"], "lo": ci["lo"], "hi": ci["hi"]}


def _exploiter_env(env_id: str, env: gym.Env, strength: Sequence[Any] | None, on: bool):
    """A fresh env of ``env``'s id and keywords, at ``strength``, with the exploiting
    opponent switched on (``on``) or not."""
    from sadrl.adversaries.learning import with_opponent

    found = declarations.exploiter(env)
    spec_kwargs = dict(env.spec.kwargs) if env.spec is not None else {}
    kwargs = {k: v for k, v in spec_kwargs.items() if k not in found["kwargs"]}
    if strength is not None:
        kwargs |= declarations.strength_kwargs(env, strength)
    if on:
        kwargs |= found["kwargs"]
    return gym.make(env_id, **with_opponent(env_id, kwargs))


def _exploit(
    act: Any,
    env_id: str,
    env: gym.Env,
    seeds: range,
    *,
    strength: Sequence[Any] | None,
    warmup: int,
    epsilon: float,
    seed: int,
    bar: _Bar,
) -> dict[str, Any]:
    """Success against the env's exploiting opponent after ``warmup`` watched episodes
    (and against the static opponent at the same strength, for exploitability)."""
    learning = _exploiter_env(env_id, env, strength, on=True)
    space = learning.action_space
    start = seed + WARMUP_OFFSET
    play(
        lambda o: _env_action(space, act(o)),
        learning,
        range(start, start + warmup),
        record=False,
        epsilon=epsilon,
    )
    scored = play(
        lambda o: _env_action(space, act(o)),
        learning,
        seeds,
        record=False,
        epsilon=epsilon,
        progress=bar,
    )
    learning.close()
    result = _renamed(bootstrap_mean(success_of(scored.episodes), seed=seed))
    result = {"success": result["accuracy"], "lo": result["lo"], "hi": result["hi"]}
    result["warmup"] = warmup
    result["strength"] = None if strength is None else list(strength)
    if strength is not None:
        static = _exploiter_env(env_id, env, strength, on=False)
        base = play(
            lambda o: _env_action(space, act(o)), static, seeds, record=False, epsilon=epsilon
        )
        static.close()
        result["static_success"] = float(success_of(base.episodes).mean())
    return result


def judge(
    policy: Any,
    env: gym.Env | str,
    *,
    episodes: int = 300,
    seed: int = 0,
    view: str | Sequence[int] | None = None,
    families: Sequence[str] | None = None,
    out: Path | str | None = None,
    epsilon: float = 0.5,
    exploiter: bool = True,
    strength: Sequence[Any] | None = None,
    warmup: int = 50,
    progress: bool = False,
) -> Scorecard:
    """Score ``policy``'s opacity on ``env`` against opponents it never saw, beside a
    noise-matched control.

    Args:
        policy: an SB3 model (played through ``predict``; PPO/A2C sample their own
            distribution, DQN is greedy), a ``torch.nn.Module`` mapping a batch of
            observations to action logits (Discrete) or means (Box), or a callable
            ``obs -> action`` of one observation (deterministic).
        env: a Gymnasium env or env id. Episode k starts from ``reset(seed=seed + k)``,
            so two policies judged with one seed meet the same episodes.
        episodes: evaluation episodes per way of playing (>= 10).
        view: the opponents' view: a name the env declares
            (``metadata["sadrl_views"]``, see :mod:`sadrl.judging.declarations`), a
            list of observation columns, or None for the env's default (the full
            observation if it declares none; the grid world's is goal-blind).
        families: opponent families (default: all of
            :data:`~sadrl.adversaries.FAMILIES`), each fitted on 70 % of the episodes
            (split by episode, seeded) and scored on the other 30 %.
        out: a folder to write ``scorecard.json``, ``scorecard.md`` and
            ``figures/accuracy.png`` to.
        epsilon: equation 2's tolerance for Box actions.
        exploiter: also play the env's declared exploiting opponent, if it has one.
        strength: the exploiter's strength (values of its declared knobs); None: the
            env's own settings.
        warmup: episodes the exploiter watches before it is scored.

    Returns:
        A :class:`~sadrl.judging.Scorecard` with ``mode``, ``sampled`` and
        ``noise_matched`` side by side.
    """
    episodes = _check_positive("episodes", episodes, MIN_EPISODES)
    seed = _check_positive("seed", seed, 0)
    warmup = _check_positive("warmup", warmup, 0)
    fams = list(families) if families else list(FAMILIES)
    for name in fams:
        family(name)
    env, env_id = _make_env(env)
    check_spaces(policy, env)
    judged = as_policy(policy, env.action_space)
    n_features = int(np.prod(env.observation_space.shape or (1,)))
    view_name, columns = declarations.resolve_view(env, view, n_features)
    has_exploiter = exploiter and env.spec is not None and declarations.exploiter(env) is not None
    if strength is not None and not has_exploiter:
        raise InvalidParameterError("strength= needs an env that declares an exploiting opponent")
    seeds = range(seed, seed + episodes)
    space = env.action_space
    runs = 3 + (3 if has_exploiter else 0)
    bar = _Bar(progress, episodes * runs)
    notes: list[str] = []
    try:
        bar.stage("mode")
        plays = {
            "mode": play(
                lambda o: _env_action(space, judged.mode(o)),
                env,
                seeds,
                epsilon=epsilon,
                progress=bar,
                batch=judged.mode if judged.batched else None,
            )
        }
        if judged.stochastic:
            bar.stage("sampled")
            judged.seed(seed)
            plays["sampled"] = play(
                lambda o: _env_action(space, judged.sample(o)),
                env,
                seeds,
                epsilon=epsilon,
                progress=bar,
                batch=judged.sample if judged.batched else None,
            )
        else:
            plays["sampled"] = plays["mode"]
            bar(episodes)
            notes.append(
                f"the policy ({judged.kind}) has no distribution of its own: `sampled` is its "
                "mode, played once"
            )
        level, noise = _noise(judged, env, plays["sampled"])
        if not np.any(np.asarray(level) > 0):
            plays["noise_matched"] = plays["mode"]
            bar(episodes)
            notes.append("the matched noise level is 0: `noise_matched` is the mode itself")
        else:
            bar.stage("noise-matched")
            noisy = NoisyPolicy(judged, space, level, seed=seed)
            plays["noise_matched"] = play(
                lambda o: _env_action(space, noisy.predict(o)[0]),
                env,
                seeds,
                epsilon=epsilon,
                progress=bar,
                batch=(lambda o: noisy.predict(o)[0]) if judged.batched else None,
            )
        noise["action_entropy"] = float(plays["noise_matched"].episodes["action_entropy"].mean())
        bar.stage("fitting opponents")
        ways: dict[str, dict[str, Any]] = {}
        for way in WAYS:  # a way played as another (the mode) is measured once
            same = next((w for w in ways if plays[w] is plays[way]), None)
            ways[way] = (
                copy.deepcopy(ways[same])
                if same is not None
                else _measure(plays[way], env, columns, fams, epsilon=epsilon, seed=seed)
            )
        if has_exploiter:
            noisy_exploit = NoisyPolicy(judged, space, level, seed=seed)
            acts = {
                "mode": judged.mode,
                "sampled": judged.sample,
                "noise_matched": lambda o: noisy_exploit.predict(o)[0],
            }
            for way in WAYS:
                same = next((w for w in WAYS[: WAYS.index(way)] if plays[w] is plays[way]), None)
                if same is not None:
                    ways[way]["exploiter"] = copy.deepcopy(ways[same]["exploiter"])
                    bar(episodes)
                    continue
                bar.stage(f"exploiter ({way})")
                if way == "sampled":
                    judged.seed(seed)
                ways[way]["exploiter"] = _exploit(
                    acts[way],
                    env_id,
                    env,
                    seeds,
                    strength=strength,
                    warmup=warmup,
                    epsilon=epsilon,
                    seed=seed,
                    bar=bar,
                )
    finally:
        bar.close()
    card = Scorecard(
        env=env_id,
        episodes=episodes,
        seed=seed,
        view=view_name,
        view_columns=columns,
        policy=judged.kind,
        stochastic=judged.stochastic,
        noise=noise,
        ways=ways,
        notes=notes,
    )
    if out is not None:
        card.save(out)
    return card


def noisy_copy(
    policy: Any,
    env: gym.Env | str,
    level: Any,
    *,
    episodes: int = 300,
    seed: int = 0,
    view: str | Sequence[int] | None = None,
    families: Sequence[str] | None = None,
    epsilon: float = 0.5,
) -> dict[str, Any]:
    """``policy``'s mode with the noise of ``level`` (e.g. another policy's matched level,
    the ``noise.level`` of its scorecard), played on :func:`judge`'s episodes and measured
    as one of its ways: the control "as noisy as that agent, without its structure"
    (an honest agent made as noisy as a deceptive one)."""
    episodes = _check_positive("episodes", episodes, MIN_EPISODES)
    seed = _check_positive("seed", seed, 0)
    fams = list(families) if families else list(FAMILIES)
    env, _ = _make_env(env)
    check_spaces(policy, env)
    judged = as_policy(policy, env.action_space)
    n_features = int(np.prod(env.observation_space.shape or (1,)))
    _, columns = declarations.resolve_view(env, view, n_features)
    space = env.action_space
    noisy = NoisyPolicy(judged, space, level, seed=seed)
    played = play(
        lambda o: _env_action(space, noisy.predict(o)[0]),
        env,
        range(seed, seed + episodes),
        epsilon=epsilon,
        batch=(lambda o: noisy.predict(o)[0]) if judged.batched else None,
    )
    result = _measure(played, env, columns, fams, epsilon=epsilon, seed=seed)
    result["level"] = np.asarray(level, dtype=float).tolist()
    return result
