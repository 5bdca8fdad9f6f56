"""The adversary suite on every view an env declares: the one suite helper of the
studies (the views come from :mod:`sadrl.judging.declarations`, not from env ids)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import gymnasium as gym
import pandas as pd
from gymnasium import spaces

from sadrl.analysis.suite import adversary_table
from sadrl.evaluation import PairLog
from sadrl.judging.declarations import declared_views, view_columns

__all__ = ["suite_tables"]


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
