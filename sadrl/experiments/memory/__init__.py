"""Deception that holds against opponents who watch many episodes (``reproduce memory``).

SAD-RL's per-episode surrogate is fooled by agents that many-episode models still
predict. This study trains against a surrogate with memory (fitted on the previous K
episodes too) and with adaptive λ (a Lagrange multiplier that holds the running
accuracy at a target), and judges every agent with the adversary suite of
:mod:`sadrl.experiments.opponents`: success against the paper's opponent, the
accuracy of every cross-episode opponent family (goal-blind in the grid world), the
goal-recognition curve (grid world), exploitability at an opponent strength with power
(Sharks and Minnows: at the learning shark's speed, ``learning_strong`` — until the
opponents study is rerun to calibrate it, a placeholder, the lead shark's speed) and the
model gain (Sharks and Minnows). A noise-matched copy of the baseline (its
action entropy matched to the agent's in the grid world, the agent's policy std copied
in for Sharks and Minnows) is judged by the same opponents, so that noise alone cannot
pass the goal.

Grid world: the collapse study's ``additive`` variant (in its first round, on the fast
path, the only one whose λ >= 0.8 agents kept reaching the goal) on the drift-free
fast-episode DQN path. Sharks and Minnows: each seed's curriculum base, continued as in
the SaM reproduction (whose base and runs are reused when that reproduction is copied
into ``OUT/sam``).

Modules: :mod:`.presets` (scales and agent kinds), :mod:`.compute` (training and
judging), :mod:`.analyze` (the goal's tests), :mod:`.report` and :mod:`.figures`.
"""

from __future__ import annotations

from sadrl.experiments.base import Experiment
from sadrl.experiments.memory.analyze import (
    GOAL_EXPLOIT,
    GOAL_SUITE,
    KEEP_SUCCESS,
    MIN_CUT,
    Criterion,
    family_means,
    final_lam,
    goal_table,
    kind_table,
    kinds_vs_baseline,
    load,
    strongest,
)
from sadrl.experiments.memory.compute import (
    ControlTask,
    agent_tasks,
    config,
    configs,
    control_task,
    control_tasks,
    missing,
    run,
)
from sadrl.experiments.memory.presets import (
    AGW_VARIANT,
    BASELINE,
    DOMAINS,
    LABELS,
    PRESETS,
    BeyondPreset,
    Kind,
    MemoryPreset,
    control_label,
    kinds,
)
from sadrl.experiments.memory.report import CRITERIA, write_report

__all__ = [
    "AGW_VARIANT",
    "BASELINE",
    "CRITERIA",
    "DOMAINS",
    "EXPERIMENT",
    "GOAL_EXPLOIT",
    "GOAL_SUITE",
    "KEEP_SUCCESS",
    "LABELS",
    "MIN_CUT",
    "PRESETS",
    "BeyondPreset",
    "ControlTask",
    "Criterion",
    "Kind",
    "MemoryPreset",
    "agent_tasks",
    "config",
    "configs",
    "control_label",
    "control_task",
    "control_tasks",
    "family_means",
    "final_lam",
    "goal_table",
    "kind_table",
    "kinds",
    "kinds_vs_baseline",
    "load",
    "missing",
    "run",
    "strongest",
    "write_report",
]

#: what ``sadrl reproduce memory`` runs
EXPERIMENT = Experiment(PRESETS, run, missing, write_report)
