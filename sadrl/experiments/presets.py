"""Experiment presets: the sweep grid and budgets of a reproduction at one scale."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["Preset"]


@dataclass(frozen=True)
class Preset:
    """One scale of a reproduction (``smoke``, ``demo``, ``quick``, ``paper``)."""

    name: str
    lams: tuple[float, ...]
    seeds: tuple[int, ...]
    episodes: int
    eval_episodes: int
    note: str = ""
    #: train on the env's batched VecEnv (the grid world's fast path), not one env;
    #: keyword-only, so the positional fields of subclasses' presets keep their places
    fast_path: bool = field(default=False, kw_only=True)
