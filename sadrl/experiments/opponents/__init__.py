"""Opponents that model you (paper §5 and §7): the adversary suite, goal recognition and
exploitability at opponent strengths with power (``sadrl reproduce opponents``).

For both domains: the agents of the domain's own reproduction (trained against the
paper's static opponent) and agents trained against the learning opponent from the
start of their λ phase ("co-adaptive"). Each agent is evaluated against the static
opponent (its episodes feed the adversary suite and, in the grid world, the goal
recogniser) and against the learning opponent after a warm-up; exploitability =
success against the static opponent − success against the learning one, per seed.
Every comparison of a SAD agent with the baseline is paired by seed.

Grid world: the opponent models see what the paper's observer sees — the goal-blind
observation (the full one, goal included, is kept as a labelled upper bound); the
exploitability is measured also at an observer strength (placement probability,
obstacles per move) calibrated on the baseline so that the learning observer costs it
at least 25 points, with the detour (extra steps) of successful episodes. Sharks and
Minnows: the suite runs on sampled and on deterministic (mean) actions; a shark that
rolls its model forward through the dynamics is compared with the model-free lead
shark at several horizons (model gain), at a shark speed calibrated so that the
baseline is neither always caught by the lead shark nor never. At the env's default
speed the learning shark catches nearly every minnow (exploitability at its ceiling for
every agent), so SaM's exploitability is also measured at the learning shark's own
calibrated speed — the speed at which the baseline's win rate against the learning
shark (after the warm-up) is nearest 0.5, ties to the faster, "met" in [0.2, 0.8] —
as ``exploitability@calibrated``, the measure SaM's claim uses.

The package: :mod:`.presets` (scales, the domains' opponents), :mod:`.configs` (the
runs and each opponent's env keywords), :mod:`.calibration`, :mod:`.compute` (train,
evaluate, cache), :mod:`.analyze` and :mod:`.claims` (tables and claims),
:mod:`.report` and :mod:`.figures`.
"""

from __future__ import annotations

from sadrl.experiments.base import Experiment
from sadrl.experiments.opponents.analyze import (
    KEYS,
    comparisons,
    curve_summary,
    detours,
    goal_distances,
    per_seed_outcomes,
)
from sadrl.experiments.opponents.calibration import (
    CALIBRATION_FILE,
    EXPLOIT_TARGET,
    LEARNING_RULE,
    SAM_LEARNING,
    CalibrationTask,
    calibrate,
    calibration_task,
    choose_strength,
    missing_parts,
)
from sadrl.experiments.opponents.claims import CLAIM_EXPLOIT, CLAIM_SUITES, EFFECTIVE
from sadrl.experiments.opponents.compute import (
    AgentTask,
    agent_task,
    agent_tasks,
    is_done,
    load_results,
    missing,
    opponent_names,
    run,
    task_done,
)
from sadrl.experiments.opponents.configs import (
    coadaptive_configs,
    strength_kwargs,
    without,
)
from sadrl.experiments.opponents.presets import (
    AGW_STRENGTHS,
    CONTROLS,
    DOMAINS,
    EXPLOITING,
    HORIZONS,
    LABELS,
    PRESETS,
    SAM_SPEEDS,
    AdversaryPreset,
)
from sadrl.experiments.opponents.report import write_report

__all__ = [
    "AGW_STRENGTHS",
    "CALIBRATION_FILE",
    "CLAIM_EXPLOIT",
    "CLAIM_SUITES",
    "CONTROLS",
    "DOMAINS",
    "EFFECTIVE",
    "EXPERIMENT",
    "EXPLOITING",
    "EXPLOIT_TARGET",
    "HORIZONS",
    "KEYS",
    "LABELS",
    "LEARNING_RULE",
    "PRESETS",
    "SAM_LEARNING",
    "SAM_SPEEDS",
    "AdversaryPreset",
    "AgentTask",
    "CalibrationTask",
    "agent_task",
    "agent_tasks",
    "calibrate",
    "calibration_task",
    "choose_strength",
    "coadaptive_configs",
    "comparisons",
    "curve_summary",
    "detours",
    "goal_distances",
    "is_done",
    "load_results",
    "missing",
    "missing_parts",
    "opponent_names",
    "per_seed_outcomes",
    "run",
    "strength_kwargs",
    "task_done",
    "without",
    "write_report",
]

#: what ``sadrl reproduce opponents`` runs
EXPERIMENT = Experiment(PRESETS, run, missing, write_report)
