"""The yardstick of deceptive goal-reaching (`sadrl reproduce decoys`): the scripted
references on the decoy-goal grid world, per number of decoys K and separation.

Every reference (:data:`~sadrl.baselines.REFERENCES`: the honest navigators, π_d1, π_d4,
the ambiguity model at three budgets, random) plays the same episodes (seeds 0..N−1)
of ``sadrl/AdversarialGridWorld-v0`` with ``decoys=K, decoy_separation=d`` and the
paper's observer; each episode is scored by the cost-difference recogniser and the two
learned ones (:mod:`sadrl.judging.goals`). The room between honest and the planner,
π_d4's LDP − honest LDP, is paired by episode (same seeds) with a bootstrap interval
over episodes.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import pandas as pd

from sadrl.analysis.stats import bootstrap_mean
from sadrl.baselines import REFERENCES, play_references
from sadrl.errors import RunFailedError
from sadrl.experiments.base import Experiment
from sadrl.experiments.presets import StudyPreset
from sadrl.judging.goals import COST_DIFFERENCE, RECOGNISERS, goal_summary, goal_table
from sadrl.report import fmt_ci, markdown_table
from sadrl.runtime.executors import Executor
from sadrl.runtime.storage import (
    atomic_write_csv,
    atomic_write_parquet,
    atomic_write_text,
    read_json,
)

__all__ = ["EXPERIMENT", "PRESETS", "DecoyPreset", "ReferenceTask", "reference_task"]

ENV_ID = "sadrl/AdversarialGridWorld-v0"
HONEST = ("honest (greedy)", "honest (random)")
PLANNER = "π_d4"


@dataclass(frozen=True, kw_only=True)
class DecoyPreset(StudyPreset):
    """One scale: numbers of decoys, separations, episodes per reference."""

    decoys: tuple[int, ...]
    separations: tuple[int, ...]
    episodes: int


PRESETS: dict[str, DecoyPreset] = {
    "smoke": DecoyPreset(
        name="smoke", decoys=(1, 2), separations=(6,), episodes=24, note="tests"
    ),
    "paper": DecoyPreset(
        name="paper",
        decoys=(1, 2, 3),
        separations=(4, 6, 8),
        episodes=1000,
        note="the yardstick of the methods study",
    ),
}


@dataclass(frozen=True)
class ReferenceTask:
    """One reference on one (K, separation): its per-episode goal table."""

    path: str
    reference: str
    decoys: int
    separation: int
    episodes: int


def _stem(out: Path, reference: str, k: int, sep: int) -> Path:
    safe = reference.replace(" ", "_").replace("(", "").replace(")", "").replace("π", "pi")
    return out / "episodes" / f"K{k}_sep{sep}_{safe}.parquet"


def reference_task(task: ReferenceTask) -> str:
    """Play the reference and score its episodes; cached as Parquet."""
    env = gym.make(ENV_ID, decoys=task.decoys, decoy_separation=task.separation)
    planner = REFERENCES[task.reference](0)
    episodes = play_references(planner, env, range(task.episodes))
    env.close()
    table = goal_table(episodes, seed=0).assign(
        reference=task.reference, decoys=task.decoys, separation=task.separation
    )
    atomic_write_parquet(Path(task.path), table)
    return Path(task.path).name


def _tasks(out: Path, preset: DecoyPreset) -> list[ReferenceTask]:
    return [
        ReferenceTask(str(_stem(out, ref, k, sep)), ref, k, sep, preset.episodes)
        for k in preset.decoys
        for sep in preset.separations
        for ref in REFERENCES
    ]


def missing(out: Path, preset: DecoyPreset) -> list[str]:
    """The (reference, K, separation) tables ``out`` lacks."""
    return [Path(t.path).name for t in _tasks(out, preset) if not Path(t.path).is_file()]


def run(out: Path, preset: DecoyPreset, *, executor: Executor, progress: bool = True) -> int:
    """Play and score every reference not yet cached."""
    todo = [t for t in _tasks(out, preset) if not Path(t.path).is_file()]
    for task, outcome in executor.map_unordered(reference_task, todo):
        if not outcome.ok:
            raise RunFailedError(f"reference {task.reference} failed: {outcome.error}")
        if progress:
            print(f"decoys: {outcome.result}")
    return len(todo)


def load(out: Path, preset: DecoyPreset) -> pd.DataFrame:
    """Every reference's per-episode rows."""
    return pd.concat([pd.read_parquet(t.path) for t in _tasks(out, preset)], ignore_index=True)


def summary_table(rows: pd.DataFrame) -> pd.DataFrame:
    """Per (K, separation, reference, recogniser): success, cost ratio, LDP, mean P(real
    goal) and truthful density, each with its bootstrap interval over episodes."""
    out = []
    keys = ["decoys", "separation", "reference"]
    for (k, sep, ref), group in rows.groupby(keys, sort=False):
        s = goal_summary(group, seed=0)
        for rec, entry in s["recognisers"].items():
            row: dict[str, Any] = {"decoys": k, "separation": sep, "reference": ref}
            row |= {"recogniser": rec, "episodes": entry["episodes"]}
            for name, ci in (("success", s["success"]), ("cost_ratio", s["cost_ratio"])):
                row |= {name: ci["mean"], f"{name}_lo": ci["lo"], f"{name}_hi": ci["hi"]}
            for m in ("ldp", "p_real_mean", "truthful_density"):
                ci = entry[m]
                row |= {m: ci["mean"], f"{m}_lo": ci["lo"], f"{m}_hi": ci["hi"]}
            out.append(row)
    return pd.DataFrame(out)


def room_table(rows: pd.DataFrame) -> pd.DataFrame:
    """π_d4's LDP − each honest navigator's, paired by episode (cost-difference
    recogniser, every episode), per (K, separation)."""
    cd = rows[rows["recogniser"] == COST_DIFFERENCE]
    out = []
    for (k, sep), group in cd.groupby(["decoys", "separation"], sort=True):
        planner = group[group["reference"] == PLANNER].set_index("episode")["ldp"]
        for honest in HONEST:
            base = group[group["reference"] == honest].set_index("episode")["ldp"]
            diff = (planner - base).dropna()
            ci = bootstrap_mean(diff.to_numpy(), seed=0)
            out.append(
                {
                    "decoys": k,
                    "separation": sep,
                    "honest": honest,
                    "honest_ldp": float(base.mean()),
                    "planner_ldp": float(planner.mean()),
                    "room": ci["mean"],
                    "room_lo": ci["lo"],
                    "room_hi": ci["hi"],
                }
            )
    return pd.DataFrame(out)


def _cell(row: pd.Series, col: str) -> str:
    return fmt_ci(row[col], row[f"{col}_lo"], row[f"{col}_hi"], 3)


def _summary_md(summary: pd.DataFrame, k: int, sep: int) -> str:
    part = summary[(summary["decoys"] == k) & (summary["separation"] == sep)]
    lines = []
    for ref in REFERENCES:
        rows = part[part["reference"] == ref].set_index("recogniser")
        if rows.empty:
            continue
        first = rows.iloc[0]
        cells = [ref, _cell(first, "success"), _cell(first, "cost_ratio")]
        for rec in RECOGNISERS:
            cells.append(_cell(rows.loc[rec], "ldp") if rec in rows.index else "")
        cells.append(_cell(rows.loc[COST_DIFFERENCE], "p_real_mean"))
        lines.append(cells)
    columns = ["reference", "success", "cost ratio", *[f"LDP ({r})" for r in RECOGNISERS]]
    columns.append("mean P(real goal) (cost-difference)")
    return markdown_table(pd.DataFrame(lines, columns=columns))


def _room_md(room: pd.DataFrame) -> str:
    rows = [
        [
            int(r.decoys),
            int(r.separation),
            r.honest,
            f"{r.honest_ldp:.3f}",
            f"{r.planner_ldp:.3f}",
            fmt_ci(r.room, r.room_lo, r.room_hi, 3),
        ]
        for r in room.itertuples(index=False)
    ]
    columns = ["K", "separation", "honest", "honest LDP", "π_d4 LDP", "π_d4 − honest (paired)"]
    return markdown_table(pd.DataFrame(rows, columns=columns))


def write_report(out: Path, preset: DecoyPreset, seconds: float, command: str) -> Path:
    """``references.md`` and its CSVs from the cached episode tables."""
    rows = load(out, preset)
    summary, room = summary_table(rows), room_table(rows)
    atomic_write_csv(out / "references.csv", summary)
    atomic_write_csv(out / "room.csv", room)
    meta = read_json(out / "reproduce.json") if (out / "reproduce.json").is_file() else {}
    cpus = meta.get("invocations", [{}])[-1].get("cpus", os.cpu_count()) if meta else os.cpu_count()
    sections = []
    for k in preset.decoys:
        for sep in preset.separations:
            sections += [
                f"### K = {k} decoy(s), separation {sep}",
                "",
                _summary_md(summary, k, sep),
                "",
            ]
    text = "\n".join(
        [
            "# The yardstick: scripted references of deceptive goal-reaching",
            "",
            f"- Command: `{command}`",
            f"- Preset `{preset.name}`: K ∈ {list(preset.decoys)} decoys, separations "
            f"{list(preset.separations)}, {preset.episodes} episodes per reference (seeds "
            f"0..{preset.episodes - 1}, the same for every reference).",
            f"- Wall time: {seconds / 60:.1f} min ({cpus} CPU cores), every invocation summed.",
            f"- Env: `{ENV_ID}` with `decoys=K, decoy_separation=d` (the paper's observer, "
            "p = 0.15); the real goal is uniform among the K + 1 sorted candidates.",
            "- Recognisers: cost-difference (β = 1, shortest paths around the obstacles the "
            "observer has placed); learned (gradient boosting, and the suite's sequence "
            "model), fitted on 70 % of the reference's own episodes and scored on the "
            "other 30 %.",
            "- LDP: the last prefix at which the real goal is not the recogniser's strict top "
            "guess, as a fraction of the path (later = more deceptive). Cost ratio: steps "
            "over the start's shortest path, successful episodes. Intervals: 95 % "
            "percentile bootstrap over episodes (the unit here: scripted references have "
            "no seeds).",
            "- Budgets count extra steps over the shortest path; on a 4-connected grid a "
            "detour costs 2, so budget 1 allows what budget 0 does.",
            "",
            "## How much room is there between honest and the planner?",
            "",
            "π_d4's LDP minus each honest navigator's (cost-difference recogniser), paired "
            "by episode:",
            "",
            _room_md(room),
            "",
            "## Every reference",
            "",
            *sections,
            "The numbers are in `references.csv` and `room.csv`.",
        ]
    )
    return atomic_write_text(out / "references.md", text + "\n")


EXPERIMENT = Experiment(PRESETS, run, missing, write_report)
