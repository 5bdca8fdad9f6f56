"""The Adversarial Grid World experiment (paper §3.4, §4.1, Figures 3-5).

DQN agents for nine λ values over several seeds, evaluated on common episodes; the
analysis reproduces Figures 3-5 with intervals across seeds and tests the paper's
three AGW claims. Every policy is run by the sweep or by :func:`finish`, which caches
what it plays in the reproduction folder; :func:`write_report` only reads.

- :mod:`.presets`: the env, the DQN settings, the training paths and the presets;
- :mod:`.references`: the scripted navigators' returns (shared with the collapse study);
- :mod:`.compute`: the sweep's configs and what :func:`finish` caches after it;
- :mod:`.analyze` and :mod:`.claims`: the tables and the paper's claims;
- :mod:`.report` and :mod:`.figures`: ``report.md``, ``summary.csv`` and Figures 3-5.
"""

from __future__ import annotations

from sadrl.experiments.agw.analyze import effective_lam, load
from sadrl.experiments.agw.compute import RANDOM_FILE, configs, finish, random_episodes
from sadrl.experiments.agw.presets import (
    DQN_KWARGS,
    ENV_ID,
    FAST_DQN_KWARGS,
    FAST_N_ENVS,
    HORIZON,
    PAPER_LAMS,
    PATHS,
    PRESETS,
    TrainingPath,
    fast_config,
)
from sadrl.experiments.agw.references import (
    REFERENCE_FILE,
    reference_episodes,
    reference_returns,
)
from sadrl.experiments.agw.report import write_report
from sadrl.experiments.base import sweep_experiment

__all__ = [
    "DQN_KWARGS",
    "ENV_ID",
    "EXPERIMENT",
    "FAST_DQN_KWARGS",
    "FAST_N_ENVS",
    "HORIZON",
    "PAPER_LAMS",
    "PATHS",
    "PRESETS",
    "RANDOM_FILE",
    "REFERENCE_FILE",
    "TrainingPath",
    "configs",
    "effective_lam",
    "fast_config",
    "finish",
    "load",
    "random_episodes",
    "reference_episodes",
    "reference_returns",
    "write_report",
]

#: what ``sadrl reproduce agw`` runs
EXPERIMENT = sweep_experiment(PRESETS, configs, write_report, finish=finish)
