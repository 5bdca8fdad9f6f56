"""NativeVecEnv: what sadrl's natively batched VecEnvs share.

Their arenas are rows of arrays, not separate env objects, so attributes and methods
reached through ``get_attr``/``env_method`` are the VecEnv's own, shared by all arenas,
and no arena is wrapped.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from itertools import repeat
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils.seeding import np_random
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from sadrl.envs.streams import ArenaStreams
from sadrl.errors import InvalidParameterError

__all__ = ["NativeVecEnv", "final_infos"]

#: n -> a function returning n new empty dicts (see :func:`_empty_infos`).
_EMPTY_LISTS: dict[int, Callable[[], list[dict[str, Any]]]] = {}


def _empty_infos(n: int) -> list[dict[str, Any]]:
    """n distinct empty dicts, from one list display of n ``{}`` compiled once per n:
    CPython's quickest way to build them (about 20 % quicker than copying one dict n
    times, a few per cent of a 2048-arena step)."""
    make = _EMPTY_LISTS.get(n)
    if make is None:
        if n <= 1 << 16:
            make = eval(compile(f"lambda: [{'{},' * n}]", "<infos>", "eval"))
        else:

            def make() -> list[dict[str, Any]]:
                return [{} for _ in repeat(None, n)]

        _EMPTY_LISTS[n] = make
    return make()


def final_infos(
    n: int, done_rows: np.ndarray, obs: np.ndarray, outcome: np.ndarray, truncated: np.ndarray
) -> list[dict[str, Any]]:
    """SB3 step infos: empty, but for each finished arena its ``terminal_observation``
    (a row of one copy of the finished arenas' observations), ``task_outcome``,
    ``is_success`` and ``TimeLimit.truncated``."""
    infos = _empty_infos(n)
    if not len(done_rows):
        return infos
    ended = outcome[done_rows]
    finished = zip(
        done_rows.tolist(),
        obs[done_rows],
        ended.tolist(),
        (ended > 0).tolist(),
        truncated[done_rows].tolist(),
        strict=True,
    )
    for i, last, value, success, cut in finished:
        infos[i] = {
            "terminal_observation": last,
            "task_outcome": value,
            "is_success": success,
            "TimeLimit.truncated": cut,
        }
    return infos


class NativeVecEnv(VecEnv):
    """An SB3 ``VecEnv`` whose arenas share one object (subclasses do the stepping).

    Arena i owns a generator (one row of :class:`~sadrl.envs.streams.ArenaStreams`),
    seeded at the next ``reset()`` from ``seed + i`` (an int, as ``VecEnv.seed``) or
    ``seed[i]`` (a sequence); a learning opponent's refits draw from a generator of
    their own, reseeded from the first arena's seed.
    """

    def _init_streams(self, seed: int | Sequence[int] | None) -> None:
        """Every arena's generator from fresh entropy; ``seed`` applies at the next reset."""
        self._draws = ArenaStreams(self.num_envs)
        self._draws.seed_from_entropy(np.arange(self.num_envs))
        self._opponent_rng = np_random(None)[0]
        if isinstance(seed, (int, np.integer)):
            self.seed(int(seed))
        elif seed is not None:
            self.seed_each(seed)

    def seed_each(self, seeds: Sequence[int]) -> None:
        """Seed arena i with ``seeds[i]`` (ints >= 0) at the next ``reset()``."""
        seeds = list(seeds)
        if len(seeds) != self.num_envs:
            raise InvalidParameterError(f"need {self.num_envs} seeds, got {len(seeds)}")
        bad = [s for s in seeds if isinstance(s, bool) or not isinstance(s, (int, np.integer))]
        if bad or min(seeds) < 0:
            raise InvalidParameterError(f"seeds must be ints >= 0, got {seeds!r}")
        self._seeds = [int(s) for s in seeds]

    def _watch_mask(self, mask: Any) -> np.ndarray | None:
        """``mask`` as one bool per arena (None: every arena)."""
        if mask is None:
            return None
        mask = np.asarray(mask, dtype=bool).reshape(-1)
        if len(mask) != self.num_envs:
            raise InvalidParameterError(f"need one watch flag per arena ({self.num_envs})")
        return mask.copy()

    def _reseed_streams(self) -> None:
        """At a reset: reseed the arenas (and the opponent's generator) that have seeds."""
        seeded = [i for i, s in enumerate(self._seeds) if s is not None]
        if seeded:
            self._draws.seed(np.array(seeded), [self._seeds[i] for i in seeded])
        if self._seeds[0] is not None:
            self._opponent_rng = np.random.default_rng([self._seeds[0], 0x5AD])
        self._reset_seeds()
        self._reset_options()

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
