"""Opponents that model the agent across episodes: the model families and the online
opponent the envs take as a plug-in (:func:`make_opponent`)."""

from __future__ import annotations

from sadrl.adversaries.families import FAMILIES, Family, family, window_features
from sadrl.adversaries.learning import (
    OPPONENT_VIEWS,
    OnlineOpponent,
    OpponentSpec,
    learns,
    make_opponent,
    with_opponent,
)

__all__ = [
    "FAMILIES",
    "OPPONENT_VIEWS",
    "Family",
    "OnlineOpponent",
    "OpponentSpec",
    "family",
    "learns",
    "make_opponent",
    "window_features",
    "with_opponent",
]
