"""The SAD-RL wrapper in every form, and the episode recorder.

- :mod:`.env`: :class:`SurrogateDeception` (a ``gym.Wrapper``) and the
  :class:`EpisodeScorer` every form shares (no torch, no Stable-Baselines3);
- :mod:`.sb3`: ``SurrogateDeceptionVecEnv``, the SB3 VecEnv form (loads SB3 when asked
  for);
- :mod:`.vector`: ``SurrogateDeceptionVectorEnv``, the Gymnasium vector form;
- :mod:`.recording`: :class:`EpisodeRecorder`, one row per episode.
"""

from __future__ import annotations

from typing import Any

from sadrl.wrappers.env import EpisodeScorer, SurrogateDeception
from sadrl.wrappers.recording import EpisodeRecorder

__all__ = [
    "EpisodeRecorder",
    "EpisodeScorer",
    "SurrogateDeception",
    "SurrogateDeceptionVecEnv",
    "SurrogateDeceptionVectorEnv",
]


def __getattr__(name: str) -> Any:
    """The forms that need heavier libraries load when first asked for."""
    if name == "SurrogateDeceptionVecEnv":
        from sadrl.wrappers.sb3 import SurrogateDeceptionVecEnv

        return SurrogateDeceptionVecEnv
    if name == "SurrogateDeceptionVectorEnv":
        from sadrl.wrappers.vector import SurrogateDeceptionVectorEnv

        return SurrogateDeceptionVectorEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
