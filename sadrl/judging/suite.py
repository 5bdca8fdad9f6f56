"""The adversary suite on every view an env declares, and the one agent evaluation the
studies share (the views and the recogniser come from
:mod:`sadrl.judging.declarations`, not from env ids)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import pandas as pd
from gymnasium import spaces

from sadrl.analysis.suite import adversary_table
from sadrl.judging import declarations
from sadrl.judging.declarations import declared_views, view_columns
from sadrl.runtime.evaluation import PairLog

if TYPE_CHECKING:
    from sadrl.training.config import TrainConfig

__all__ = ["OWN_VIEW", "JudgedEvaluation", "judge_evaluation", "suite_tables"]


def suite_tables(
    pairs: PairLog,
    env_id: str,
    *,
    families: Mapping[str, Sequence[str]] | Sequence[str] | None = None,
    epsilon: float = 0.5,
    seed: int = 0,
) -> pd.DataFrame:
    """:func:`~sadrl.analysis.suite.adversary_table` on ``pairs`` under each view the
    env declares, in its order, with a ``view`` column. ``families``: one list for
    every view, or ``{view: families}`` to pick views and their families (None: every
    family on every view)."""
    env = gym.make(env_id)
    space = env.action_space
    env.close()
    n_actions = int(space.n) if isinstance(space, spaces.Discrete) else None
    views = declared_views(env_id)
    if isinstance(families, Mapping):
        chosen = {view: list(fams) for view, fams in families.items()}
    else:
        chosen = {view: None if families is None else list(families) for view in views}
    obs, actions, episode, step = pairs.arrays()
    tables = [
        adversary_table(
            view_columns(obs, views[view]),
            actions,
            episode,
            step,
            n_actions=n_actions,
            families=fams,
            epsilon=epsilon,
            seed=seed,
        ).assign(view=view)
        for view, fams in chosen.items()
    ]
    return pd.concat(tables, ignore_index=True)


#: The ``view`` label of SAD-RL's own per-episode surrogate in a suite table.
OWN_VIEW = "own (per episode)"


@dataclass
class JudgedEvaluation:
    """One evaluation of a trained model with its pairs judged: the episode rows, the
    suite (every declared view; SAD-RL's per-episode surrogate as view
    :data:`OWN_VIEW` when asked) and the summarised goal-recognition curve where the
    env declares a recogniser."""

    episodes: pd.DataFrame
    suite: pd.DataFrame
    curve: pd.DataFrame | None


def judge_evaluation(
    model: Any,
    config: TrainConfig,
    episodes: int,
    *,
    deterministic: bool,
    run_id: str | None = None,
    warmup: int = 0,
    families: Mapping[str, Sequence[str]] | Sequence[str] | None = None,
    within: bool = True,
    recognise: bool = True,
    policy: str | None = None,
) -> JudgedEvaluation:
    """Evaluate ``model`` on ``config``'s env (the studies' common episodes,
    :func:`~sadrl.runtime.evaluation.evaluate_model`) with its pairs recorded, and judge them:
    the one agent evaluation the studies share. ``policy`` labels the suite's rows."""
    from sadrl.adversaries.goal_recognition import summarize_curve
    from sadrl.analysis.suite import within_episode_row
    from sadrl.runtime.evaluation import evaluate_model
    from sadrl.training.factory import make_env

    pairs = PairLog()
    frame = evaluate_model(
        model,
        config,
        episodes,
        deterministic=deterministic,
        run_id=run_id,
        warmup=warmup,
        pairs=pairs,
    )
    tables = [
        suite_tables(pairs, config.env, families=families, epsilon=config.epsilon, seed=config.seed)
    ]
    if within:
        tables.append(within_episode_row(frame).assign(view=OWN_VIEW))
    suite = pd.concat(tables, ignore_index=True)
    if policy is not None:
        suite = suite.assign(policy=policy)
    curve = None
    recogniser = declarations.recogniser(config.env) if recognise else None
    if recogniser is not None:
        obs, actions, episode, _ = pairs.arrays()
        env = make_env(config)()
        try:
            curve = summarize_curve(recogniser(obs, actions, episode, env))
        finally:
            env.close()
    return JudgedEvaluation(frame, suite, curve)
