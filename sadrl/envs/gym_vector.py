"""Gymnasium ``VectorEnv`` forms of sadrl's batched envs (their ``vector_entry_point``).

``gymnasium.make_vec("sadrl/AdversarialGridWorld-v0", num_envs=64,
vectorization_mode="vector_entry_point")`` gives the natively batched env as a
Gymnasium vector env, for CleanRL-style loops. It is a thin view of the SB3 VecEnv
(:class:`~sadrl.envs.native.NativeVecEnv`): the same arrays, the same episodes, in
Gymnasium's same-step autoreset mode (a finished arena is reset within the step; its
last observation and info are in ``info["final_obs"]`` and ``info["final_info"]``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from sadrl.envs.native import NativeVecEnv
from sadrl.errors import InvalidParameterError

__all__ = ["NativeVectorEnv", "grid_world_vector", "sharks_minnows_vector"]

#: SB3's per-arena info keys that Gymnasium carries elsewhere (final_obs, truncations).
_SB3_KEYS = ("terminal_observation", "TimeLimit.truncated")


class NativeVectorEnv(VectorEnv):
    """A Gymnasium vector env over a natively batched SB3 VecEnv (same-step autoreset).

    ``reset(seed=s)`` seeds arena i with ``s + i`` (or ``s[i]`` for a list), so arena i
    plays the single env's episodes for that seed.
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.SAME_STEP}  # noqa: RUF012

    def __init__(self, venv: NativeVecEnv) -> None:
        self.venv = venv
        self.num_envs = venv.num_envs
        self.single_observation_space = venv.observation_space
        self.single_action_space = venv.action_space
        self.observation_space = batch_space(venv.observation_space, venv.num_envs)
        self.action_space = batch_space(venv.action_space, venv.num_envs)
        self.render_mode = None

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start every arena afresh (seeded as the class docstring says)."""
        if options:
            raise InvalidParameterError("sadrl's vector envs take no reset options")
        if isinstance(seed, (list, tuple, np.ndarray)):
            self.venv.seed_each([s.item() if isinstance(s, np.generic) else s for s in seed])
        elif seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
                raise InvalidParameterError(f"seed must be an int or a list of ints, got {seed!r}")
            self.venv.seed(int(seed))
        return self.venv.reset(), {}

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """One step of every arena; finished arenas start again at once."""
        obs, rewards, dones, sb3_infos = self.venv.step(np.asarray(actions))
        truncations = np.array(
            [bool(info.get("TimeLimit.truncated", False)) for info in sb3_infos], dtype=bool
        )
        terminations = dones & ~truncations
        infos: dict[str, Any] = {}
        for i in np.flatnonzero(dones).tolist():
            final = {k: v for k, v in sb3_infos[i].items() if k not in _SB3_KEYS}
            final_obs = sb3_infos[i]["terminal_observation"]
            infos = self._add_info(infos, {"final_obs": final_obs, "final_info": final}, i)
        return obs, rewards.astype(np.float64), terminations, truncations, infos

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """Each arena's attribute ``name`` (the batched env's own, shared by all arenas)."""
        return tuple(self.venv.get_attr(name))

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """Call the batched env's method ``name`` once per arena (as ``SyncVectorEnv``)."""
        return tuple(self.venv.env_method(name, *args, **kwargs))

    def close_extras(self, **kwargs: Any) -> None:
        self.venv.close()


def grid_world_vector(num_envs: int, **kwargs: Any) -> NativeVectorEnv:
    """The batched Adversarial Grid World as a Gymnasium vector env."""
    from sadrl.envs.grid_world_vec import AdversarialGridWorldVecEnv

    return NativeVectorEnv(AdversarialGridWorldVecEnv(num_envs, **kwargs))


def sharks_minnows_vector(num_envs: int, **kwargs: Any) -> NativeVectorEnv:
    """The batched Sharks and Minnows as a Gymnasium vector env."""
    from sadrl.envs.sharks_minnows_vec import SharksAndMinnowsVecEnv

    return NativeVectorEnv(SharksAndMinnowsVecEnv(num_envs, **kwargs))
