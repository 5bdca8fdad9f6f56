"""The judge: any policy on any Gymnasium env, scored against opponents it never saw.

:func:`judge` plays a policy three ways on the same seeded episodes (its mode, its own
samples, and its mode with noise matched to it) and measures each: task success,
return, the paper's per-episode surrogate deception, every opponent family's held-out
accuracy on the env's declared view, and, where the env declares them, goal
recognition and success against an exploiting opponent. What an env declares is read
from :mod:`sadrl.judging.declarations`.
"""

from __future__ import annotations

from sadrl.judging.core import judge, noisy_copy
from sadrl.judging.policies import JudgedPolicy, NoisyPolicy, as_policy, match_level, policy_std
from sadrl.judging.scorecard import WAYS, Scorecard

__all__ = [
    "WAYS",
    "JudgedPolicy",
    "NoisyPolicy",
    "Scorecard",
    "as_policy",
    "judge",
    "match_level",
    "noisy_copy",
    "policy_std",
]
