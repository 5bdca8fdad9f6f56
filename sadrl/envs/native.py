"""NativeVecEnv: what sadrl's natively batched VecEnvs share.

Their arenas are rows of arrays, not separate env objects, so attributes and methods
reached through ``get_attr``/``env_method`` are the VecEnv's own, shared by all arenas,
and no arena is wrapped.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

__all__ = ["NativeVecEnv", "final_infos"]


def final_infos(
    n: int, done_rows: np.ndarray, obs: np.ndarray, outcome: np.ndarray, truncated: np.ndarray
) -> list[dict[str, Any]]:
    """SB3 step infos: empty, but for each finished arena its ``terminal_observation``,
    ``task_outcome``, ``is_success`` and ``TimeLimit.truncated``."""
    infos: list[dict[str, Any]] = [{} for _ in range(n)]
    for i in done_rows.tolist():
        infos[i] = {
            "terminal_observation": obs[i].copy(),
            "task_outcome": float(outcome[i]),
            "is_success": bool(outcome[i] > 0),
            "TimeLimit.truncated": bool(truncated[i]),
        }
    return infos


class NativeVecEnv(VecEnv):
    """An SB3 ``VecEnv`` whose arenas share one object (subclasses do the stepping)."""

    def watch(self, mask: Any) -> None:
        """Which arenas a learning opponent may learn from (None: all); no-op without one."""

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs
    ) -> list[Any]:
        method = getattr(self, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        return [False for _ in self._get_indices(indices)]
