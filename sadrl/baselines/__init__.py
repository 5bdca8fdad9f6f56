"""Scripted reference policies: navigators and simple policies with SB3's ``predict``
signature (:mod:`.navigators`), and the deceptive planners of the decoy-goal grid world
(:mod:`.deceptive`), which play the env with its state in hand."""

from __future__ import annotations

from sadrl.baselines.deceptive import (
    REFERENCES,
    DeceptivePlanner,
    last_deceptive_cell,
    play_references,
)
from sadrl.baselines.navigators import (
    NAVIGATORS,
    ConstantPolicy,
    GoalwardNavigator,
    GreedyNavigator,
    RandomPolicy,
    StallNavigator,
)

__all__ = [
    "NAVIGATORS",
    "REFERENCES",
    "ConstantPolicy",
    "DeceptivePlanner",
    "GoalwardNavigator",
    "GreedyNavigator",
    "RandomPolicy",
    "StallNavigator",
    "last_deceptive_cell",
    "play_references",
]
