"""Opponents that model the agent across episodes: families, online opponents, the suite."""

from __future__ import annotations

from sadrl.adversaries.families import FAMILIES, Family, family, window_features
from sadrl.adversaries.opponent import OnlineOpponent, OpponentSpec

__all__ = ["FAMILIES", "Family", "OnlineOpponent", "OpponentSpec", "family", "window_features"]
