"""The SAD-RL objective of recorded episodes: what each reward kind pays (pure).

An evaluation table holds each episode's outcome, accuracy and length, so the return
an agent would earn under any reward kind and λ can be computed after the fact, e.g.
equation 1 for agents trained with another reward, or for scripted references.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from sadrl.deception import terminal_reward

__all__ = ["objective_returns"]


def objective_returns(frame: pd.DataFrame, lam: float, reward: str, horizon: int) -> pd.Series:
    """Per-episode terminal reward of ``reward`` at ``lam`` (H = ``horizon``).

    Uses the columns ``task_outcome``, ``surrogate_accuracy`` and ``length`` (and
    ``env_reward`` for ``"additive"``). An episode longer than the horizon is an error:
    the formulas would flip the sign of the reward.
    """
    if (frame["length"] > horizon).any():
        raise ValueError(f"an episode is longer than the horizon H = {horizon}")
    values = [
        terminal_reward(
            reward,
            task_outcome=float(row.task_outcome),
            final_reward=float(getattr(row, "env_reward", np.nan)),
            accuracy=float(row.surrogate_accuracy),
            lam=float(lam),
            horizon=int(horizon),
            length=int(row.length),
        )
        for row in frame.itertuples(index=False)
    ]
    return pd.Series(values, index=frame.index, dtype=float, name="objective")
