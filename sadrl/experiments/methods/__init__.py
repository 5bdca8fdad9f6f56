"""The field's deception methods head to head with SAD-RL (``sadrl reproduce methods``).

- :mod:`.presets`: the methods, their weights (fixed before any run) and the scales;
- :mod:`.compute`: train, judge (mode, sampled, noise-matched, the honest learner made
  as noisy) and play the scripted references on the same episodes;
- :mod:`.analyze`: per-seed measures and the leaderboard; :mod:`.goal_test`: the test
  decided before any run; :mod:`.report` and :mod:`.figures`.
"""

from __future__ import annotations

from sadrl.experiments.base import Experiment
from sadrl.experiments.methods.compute import missing, run
from sadrl.experiments.methods.presets import (
    GRID_METHODS,
    PRESETS,
    SAM_METHODS,
    Method,
    MethodsPreset,
    grid_config,
)
from sadrl.experiments.methods.report import write_report

__all__ = [
    "EXPERIMENT",
    "GRID_METHODS",
    "PRESETS",
    "SAM_METHODS",
    "Method",
    "MethodsPreset",
    "grid_config",
    "missing",
    "run",
    "write_report",
]

#: what ``sadrl reproduce methods`` runs
EXPERIMENT = Experiment(PRESETS, run, missing, write_report)
