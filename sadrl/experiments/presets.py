"""Experiment presets: the scale of a reproduction (``smoke``, ``quick``, ``paper``, ...).

Every study's preset derives from :class:`StudyPreset` and is built by keyword, so a
new field never shifts another; :class:`Preset` is the scale of a study that is a
sweep over λ and seeds.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Preset", "StudyPreset"]


@dataclass(frozen=True, kw_only=True)
class StudyPreset:
    """One scale of a study: its name and one line on what it is for."""

    name: str
    note: str = ""


@dataclass(frozen=True, kw_only=True)
class Preset(StudyPreset):
    """One scale of a sweep over λ and seeds (``smoke``, ``demo``, ``quick``, ``paper``)."""

    lams: tuple[float, ...]
    seeds: tuple[int, ...]
    episodes: int
    eval_episodes: int
    #: how the runs train, for experiments that offer several ways (the grid world's
    #: ``paper`` path on one env, its ``fast`` paths on batched arenas)
    path: str = "paper"
