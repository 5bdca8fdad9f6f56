"""Scripted navigators on the grid world: the returns equation 1 pays a fixed policy.

Each navigator of :data:`~sadrl.baselines.NAVIGATORS` plays the common evaluation
episodes through the real env and the SAD-RL scorer; the grid-world report and the
collapse study set the agents' returns beside theirs.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import pandas as pd
from scipy.stats import binomtest

from sadrl.analysis.objectives import objective_returns
from sadrl.analysis.stats import mean_ci
from sadrl.baselines import NAVIGATORS
from sadrl.experiments.agw.presets import ENV_ID, HORIZON
from sadrl.runtime.evaluation import evaluate_model
from sadrl.training.config import TrainConfig

__all__ = ["REFERENCE_FILE", "reference_episodes", "reference_returns"]

#: The scripted navigators' evaluation episodes, under a reproduction's folder.
REFERENCE_FILE = "baselines/references.parquet"


def reference_episodes(episodes: int, env_kwargs: dict[str, Any] | None = None) -> pd.DataFrame:
    """Each scripted navigator of :data:`~sadrl.baselines.NAVIGATORS` on the common
    evaluation episodes, through the real env (``env_kwargs`` changes its defaults) and
    the SAD-RL scorer; one row per episode, ``policy`` naming the navigator."""
    config = TrainConfig.from_flat(
        env=ENV_ID, algo="dqn", lam=0.0, reward="paper", env_kwargs=dict(env_kwargs or {})
    )
    space = gym.make(ENV_ID).observation_space
    frames = []
    for name, (cls, _) in NAVIGATORS.items():
        frame = evaluate_model(cls(space, seed=0), config, episodes)
        frames.append(frame.assign(policy=name))
    return pd.concat(frames, ignore_index=True)


def reference_returns(
    lams: Sequence[float],
    episodes: int = 300,
    *,
    reward: str = "paper",
    frame: pd.DataFrame | None = None,
) -> pd.DataFrame:
    """Mean return of ``reward`` at each λ, goal rate and A of every scripted navigator.

    One row per (navigator, λ), with 95 % intervals over episodes (the navigators are
    fixed policies, so their episodes are independent draws): a t-interval for the
    return and A, a Wilson interval for the goal rate. ``frame`` reuses the episodes
    of :func:`reference_episodes`.
    """
    frame = reference_episodes(episodes) if frame is None else frame
    rows = []
    for name, group in frame.groupby("policy", sort=False):
        wins = int(group["success"].astype(bool).sum())
        goal_ci = binomtest(wins, len(group)).proportion_ci(method="wilson")
        acc = mean_ci(group["surrogate_accuracy"].to_numpy(float))
        for lam in lams:
            ret = mean_ci(objective_returns(group, lam, reward, HORIZON).to_numpy())
            rows.append(
                {
                    "policy": name,
                    "lam": float(lam),
                    "episodes": len(group),
                    "goal_rate": wins / len(group),
                    "goal_rate_lo": goal_ci.low,
                    "goal_rate_hi": goal_ci.high,
                    "accuracy": acc[0],
                    "accuracy_lo": acc[1],
                    "accuracy_hi": acc[2],
                    "return": ret[0],
                    "return_lo": ret[1],
                    "return_hi": ret[2],
                }
            )
    return pd.DataFrame(rows)
