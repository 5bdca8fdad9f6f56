"""sadrl: Surrogate-Augmented Deception in Reinforcement Learning.

Importing the package registers its environments with Gymnasium
(``sadrl/AdversarialGridWorld-v0``, ``sadrl/SharksAndMinnows-v0``).
"""

from __future__ import annotations

from typing import Any

from sadrl.deception import paper_reward, surrogate_accuracy
from sadrl.envs import register_envs
from sadrl.errors import (
    IncompatibleSpaceError,
    InvalidActionError,
    InvalidParameterError,
    MissingTaskOutcomeError,
    OutputError,
    SadrlError,
    UnknownNameError,
)
from sadrl.surrogates.presets import PRESETS, SURROGATES, make_surrogate
from sadrl.wrappers.env import SurrogateDeception
from sadrl.wrappers.recording import EpisodeRecorder

register_envs()


def __getattr__(name: str) -> Any:
    """Forms that need optional heavy libraries load when first asked for:
    ``SurrogateDeceptionVecEnv`` (Stable-Baselines3, torch),
    ``SurrogateDeceptionVectorEnv`` (Gymnasium's vector API) and the judge
    (``judge``, ``Scorecard``: scikit-learn's opponent families, pandas)."""
    if name == "SurrogateDeceptionVecEnv":
        from sadrl.wrappers.sb3 import SurrogateDeceptionVecEnv

        return SurrogateDeceptionVecEnv
    if name == "SurrogateDeceptionVectorEnv":
        from sadrl.wrappers.vector import SurrogateDeceptionVectorEnv

        return SurrogateDeceptionVectorEnv
    if name in ("judge", "Scorecard"):
        import sadrl.judging

        return getattr(sadrl.judging, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__version__ = "0.1.0"

__all__ = [
    "PRESETS",
    "SURROGATES",
    "EpisodeRecorder",
    "IncompatibleSpaceError",
    "InvalidActionError",
    "InvalidParameterError",
    "MissingTaskOutcomeError",
    "OutputError",
    "SadrlError",
    "Scorecard",
    "SurrogateDeception",
    "SurrogateDeceptionVecEnv",
    "SurrogateDeceptionVectorEnv",
    "UnknownNameError",
    "__version__",
    "judge",
    "make_surrogate",
    "paper_reward",
    "register_envs",
    "surrogate_accuracy",
]
