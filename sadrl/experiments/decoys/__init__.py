"""The yardstick of deceptive goal-reaching (`sadrl reproduce decoys`): the scripted
references on the decoy-goal grid world, per number of decoys K and separation.

Every reference (:data:`~sadrl.baselines.REFERENCES`: the honest navigators, π_d1, π_d4,
the ambiguity model at three budgets, random) plays the same episodes (seeds 0..N−1)
of ``sadrl/AdversarialGridWorld-v0`` with ``decoys=K, decoy_separation=d`` and the
paper's observer; each episode is scored by the cost-difference recogniser and the two
learned ones (:mod:`sadrl.judging.goals`). The room between honest and the planner,
π_d4's LDP − honest LDP, is paired by episode (same seeds) with a bootstrap interval
over episodes.

Modules: :mod:`.presets` (scales), :mod:`.compute` (playing and scoring the references,
cached), :mod:`.analyze` (the tables) and :mod:`.report`.
"""

from __future__ import annotations

from sadrl.baselines import REFERENCES
from sadrl.experiments.base import Experiment
from sadrl.experiments.decoys.analyze import HONEST, PLANNER, room_table, summary_table
from sadrl.experiments.decoys.compute import (
    ReferenceTask,
    load,
    missing,
    reference_task,
    run,
)
from sadrl.experiments.decoys.presets import ENV_ID, PRESETS, DecoyPreset
from sadrl.experiments.decoys.report import write_report

__all__ = [
    "ENV_ID",
    "EXPERIMENT",
    "HONEST",
    "PLANNER",
    "PRESETS",
    "REFERENCES",
    "DecoyPreset",
    "ReferenceTask",
    "load",
    "missing",
    "reference_task",
    "room_table",
    "run",
    "summary_table",
    "write_report",
]

#: what ``sadrl reproduce decoys`` runs
EXPERIMENT = Experiment(PRESETS, run, missing, write_report)
