"""The decoys study's report: ``references.md`` and its CSVs, from the cached episode
tables (read only). Each table is built by one small function."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from sadrl.baselines import REFERENCES
from sadrl.experiments.decoys.analyze import room_table, summary_table
from sadrl.experiments.decoys.compute import load
from sadrl.experiments.decoys.presets import ENV_ID, DecoyPreset
from sadrl.judging.goals import COST_DIFFERENCE, RECOGNISERS
from sadrl.report import ci_cell, fmt_ci, machine_line, markdown_table
from sadrl.runtime.storage import atomic_write_csv, atomic_write_text

__all__ = ["write_report"]


def _summary_md(summary: pd.DataFrame, k: int, sep: int) -> str:
    """Every reference's row on one (K, separation): success, cost ratio, LDP per
    recogniser and mean P(real goal)."""
    part = summary[(summary["decoys"] == k) & (summary["separation"] == sep)]
    lines = []
    for ref in REFERENCES:
        rows = part[part["reference"] == ref].set_index("recogniser")
        if rows.empty:
            continue
        first = rows.iloc[0]
        cells = [ref, ci_cell(first, "success"), ci_cell(first, "cost_ratio")]
        for rec in RECOGNISERS:
            cells.append(ci_cell(rows.loc[rec], "ldp") if rec in rows.index else "")
        cells.append(ci_cell(rows.loc[COST_DIFFERENCE], "p_real_mean"))
        lines.append(cells)
    columns = ["reference", "success", "cost ratio", *[f"LDP ({r})" for r in RECOGNISERS]]
    columns.append("mean P(real goal) (cost-difference)")
    return markdown_table(pd.DataFrame(lines, columns=columns))


def _room_md(room: pd.DataFrame) -> str:
    """π_d4's LDP against each honest navigator's, per (K, separation)."""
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
            machine_line(out, seconds),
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
