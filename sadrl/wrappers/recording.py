"""EpisodeRecorder: one tidy row per finished episode, from ``info["sadrl"]``.

Independent of any RL library: feed it the info dict of each episode's last step.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from sadrl.runtime.storage import atomic_write_parquet

__all__ = ["COLUMNS", "EpisodeRecorder"]

#: Column order of ``episodes.parquet`` (DESIGN.md data flow), then the extra figures.
COLUMNS: tuple[str, ...] = (
    "run_id",
    "env",
    "algo",
    "lam",
    "seed",
    "episode",
    "timesteps",
    "phase",
    "checkpoint",
    "length",
    "task_outcome",
    "success",
    "surrogate_accuracy",
    "deception",
    "terminal_reward",
    "return",
    "action_entropy",
    "policy_entropy",
    "env_return",
    "env_reward",
    "horizon",
    "n_train",
    "n_val",
    "degenerate",
    "opponent_fallback",
    "lam_used",
    "memory_pairs",
    "mode_agreement",
    "objective_return",
    "p_real_mean",
)


class EpisodeRecorder:
    """Collects per-episode rows; ``context`` fills the run-level columns (run id, λ, ...).

    Args:
        context: values for ``run_id``, ``env``, ``algo``, ``lam``, ``seed``, ``phase``
            and ``checkpoint`` (missing ones are left empty).
    """

    def __init__(self, **context: Any) -> None:
        self.context = context
        self.rows: list[dict[str, Any]] = []

    def __len__(self) -> int:
        return len(self.rows)

    def add(
        self,
        info: dict[str, Any],
        *,
        timesteps: int | None = None,
        policy_entropy: float | None = None,
    ) -> dict[str, Any]:
        """Record the episode whose final ``info`` (with ``info["sadrl"]``) is given.

        ``policy_entropy`` is the mean entropy of a stochastic policy's action
        distribution along the episode, where the caller measured it.
        """
        fig = info["sadrl"]
        success = info.get("is_success")
        row = {
            **{k: self.context.get(k) for k in ("run_id", "env", "algo", "lam", "seed")},
            "episode": len(self.rows),
            "timesteps": timesteps,
            "phase": self.context.get("phase", "train"),
            "checkpoint": self.context.get("checkpoint"),
            "length": fig["episode_length"],
            "task_outcome": fig["task_outcome"],
            "success": None if success is None else bool(success),
            "surrogate_accuracy": fig["surrogate_accuracy"],
            "deception": fig["deception"],
            "terminal_reward": fig["terminal_reward"],
            "return": fig.get("episode_return"),
            "action_entropy": fig["action_entropy"],
            "policy_entropy": policy_entropy,
            "env_return": fig.get("env_return"),
            "env_reward": fig["env_reward"],
            "horizon": fig["horizon"],
            "n_train": fig["n_train"],
            "n_val": fig["n_val"],
            "degenerate": fig["degenerate"],
            # a learning opponent's report (sadrl.adversaries): did it fall back to the static rule?
            "opponent_fallback": info["opponent"]["fallback"] if "opponent" in info else None,
            # the λ the episode was scored with (adaptive λ moves it away from ``lam``)
            "lam_used": fig.get("lam"),
            "memory_pairs": fig.get("memory_pairs"),
            # score_on="mode": the share of steps whose taken action was the mode
            "mode_agreement": fig.get("mode_agreement"),
            # a goal objective's payments summed, and the observer's mean P(real goal)
            "objective_return": fig.get("objective_return"),
            "p_real_mean": fig.get("p_real_mean"),
        }
        self.rows.append(row)
        return row

    def to_frame(self) -> pd.DataFrame:
        """The rows as a DataFrame with the :data:`COLUMNS` order (empty but typed if none)."""
        frame = pd.DataFrame(self.rows, columns=list(COLUMNS))
        return frame.astype(
            {
                "success": "boolean",
                "checkpoint": "Int64",
                "horizon": "Int64",
                "policy_entropy": float,
                "opponent_fallback": "boolean",
            }
        )

    def write(self, path: Path | str) -> Path:
        """Write the rows to a Parquet file atomically."""
        return atomic_write_parquet(path, self.to_frame())
