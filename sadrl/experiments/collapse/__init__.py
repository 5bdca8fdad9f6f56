"""Why the grid world collapses at λ ≥ 0.8: reward, learner, time and budget variants.

Each variant changes one thing of the committed grid-world set-up (on the drift-free
fast-episode DQN path) and is trained for the same λ × seed grid. Every agent is
evaluated on the common episodes and judged by its goal rate, its deception (the
per-episode training surrogate), the equation-1 return it earns (beside scripted
navigators' returns at the same λ,
:func:`~sadrl.experiments.agw.references.reference_returns`) and the accuracy of
goal-blind cross-episode opponents (the adversary suite on observations without the goal
features).

- :mod:`.presets`: the variants, the suite's views and the presets;
- :mod:`.compute`: every agent trained, evaluated and judged, then the navigators;
- :mod:`.analyze`: the tables; :mod:`.claims`: what they say;
- :mod:`.report` and :mod:`.figures`: ``report.md``, the CSV tables and the figure.
"""

from __future__ import annotations

from sadrl.experiments.agw.references import reference_episodes, reference_returns
from sadrl.experiments.base import Experiment
from sadrl.experiments.collapse.analyze import (
    collapse_table,
    own_reward_table,
    per_model,
    summarize,
    sweet_spots,
)
from sadrl.experiments.collapse.claims import explanations, fixes
from sadrl.experiments.collapse.compute import AgentTask, missing, run, tasks
from sadrl.experiments.collapse.presets import (
    LAMS,
    PPO_KWARGS,
    PRESETS,
    SUITE_FAMILIES,
    SUITE_FILE,
    VARIANTS,
    VARIANTS_BY_NAME,
    VIEWS,
    Variant,
    VariantsPreset,
    configs,
    variant_config,
)
from sadrl.experiments.collapse.report import write_report

__all__ = [
    "EXPERIMENT",
    "LAMS",
    "PPO_KWARGS",
    "PRESETS",
    "SUITE_FAMILIES",
    "SUITE_FILE",
    "VARIANTS",
    "VARIANTS_BY_NAME",
    "VIEWS",
    "AgentTask",
    "Variant",
    "VariantsPreset",
    "collapse_table",
    "configs",
    "explanations",
    "fixes",
    "missing",
    "own_reward_table",
    "per_model",
    "reference_episodes",
    "reference_returns",
    "run",
    "summarize",
    "sweet_spots",
    "tasks",
    "variant_config",
    "write_report",
]

#: what ``sadrl reproduce agw-variants`` runs
EXPERIMENT = Experiment(PRESETS, run, missing, write_report)
