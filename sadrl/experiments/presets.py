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
    #: how the runs train, for experiments that offer several ways (the grid world's
    #: ``paper`` path on one env, its ``fast`` paths on batched arenas); keyword-only,
    #: so the positional fields of subclasses' presets keep their places
    path: str = field(default="paper", kw_only=True)
