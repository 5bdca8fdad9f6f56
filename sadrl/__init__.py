"""sadrl: Surrogate-Augmented Deception in Reinforcement Learning.

Importing the package registers its environments with Gymnasium
(``sadrl/AdversarialGridWorld-v0``, ``sadrl/SharksAndMinnows-v0``).
"""

from __future__ import annotations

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
from sadrl.recording import EpisodeRecorder
from sadrl.surrogates import PRESETS, make_surrogate
from sadrl.wrappers import SurrogateDeception, SurrogateDeceptionVecEnv

register_envs()

__version__ = "0.1.0"

__all__ = [
    "PRESETS",
    "EpisodeRecorder",
    "IncompatibleSpaceError",
    "InvalidActionError",
    "InvalidParameterError",
    "MissingTaskOutcomeError",
    "OutputError",
    "SadrlError",
    "SurrogateDeception",
    "SurrogateDeceptionVecEnv",
    "UnknownNameError",
    "__version__",
    "make_surrogate",
    "paper_reward",
    "register_envs",
    "surrogate_accuracy",
]
