"""The methods study's report: the goal test first, then each domain's leaderboard for
mode and sampled actions, the references on the same episodes, the figures, and what
SAD-RL looks like beside the others — every number read from the cached tables."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from sadrl.experiments.methods import analyze as an
from sadrl.experiments.methods.compute import SEPARATION
from sadrl.experiments.methods.figures import curve_figure, pareto_figure
from sadrl.experiments.methods.goal_test import CUT, KEEP, RECOGNISED_BY, goal_test
from sadrl.experiments.methods.presets import GRID_ENV, MethodsPreset
from sadrl.judging.goals import COST_DIFFERENCE
from sadrl.report import fmt_ci, machine_line, markdown_table, save_figure
from sadrl.runtime.storage import atomic_write_csv, atomic_write_text

__all__ = ["write_report"]

#: the leaderboard's columns: measure -> header
COLUMNS = {
    "success": "success",
    "cost_ratio": "cost ratio",
    f"ldp ({COST_DIFFERENCE})": "LDP (cost-diff.)",
    "ldp (learned (boosting))": "LDP (boosting)",
    "ldp (learned (sequence))": "LDP (sequence)",
    f"p_real_mean ({COST_DIFFERENCE})": "mean P(real)",
    "strongest": "strongest goal-blind model",
}


def _cell(value: float, lo: float, hi: float) -> str:
    return "—" if pd.isna(value) else fmt_ci(value, lo, hi, 3)


def _board_table(board: pd.DataFrame, domain: str, k: int, way: str) -> str:
    part = board[(board["domain"] == domain) & (board["decoys"] == k) & (board["way"] == way)]
    rows = []
    for method, group in part.groupby("method", sort=False):
        cells = {"method": method}
        by = group.set_index("measure")
        for measure, header in COLUMNS.items():
            if measure in by.index:
                r = by.loc[measure]
                cells[header] = _cell(r["value"], r["lo"], r["hi"])
        rows.append(cells)
    return markdown_table(pd.DataFrame(rows).fillna("—"))


def _diff_table(board: pd.DataFrame, domain: str, k: int, way: str) -> str:
    part = board[(board["domain"] == domain) & (board["decoys"] == k) & (board["way"] == way)]
    keys = ["success", f"ldp ({COST_DIFFERENCE})", "ldp (learned (boosting))", "strongest"]
    rows = []
    for method, group in part.groupby("method", sort=False):
        by = group.set_index("measure")
        cells = {"method": method}
        for measure in [m for m in keys if m in by.index]:
            r = by.loc[measure]
            for name in ("vs honest", "vs noise"):
                header = f"{COLUMNS[measure]} {name}"
                cells[header] = _cell(r[name], r[f"{name} lo"], r[f"{name} hi"])
        rows.append(cells)
    return markdown_table(pd.DataFrame(rows).fillna("—"))


def _yes(flag: Any) -> str:
    return "**yes**" if bool(flag) else "no"


def _goal_rows(test: pd.DataFrame) -> str:
    rows = []
    for r in test.to_dict("records"):
        where = "SaM" if r["domain"] == "sam" else f"grid, K = {r['decoys']}"
        rows.append(
            {
                "domain": where,
                "method": r["method"],
                f"success − {KEEP:g} × honest": fmt_ci(
                    r["keep_margin"], r["keep_lo"], r["keep_hi"]
                ),
                "deceives (goals)": _yes(r.get("deceives_goals"))
                if r["domain"] == "grid"
                else "n/a",
                f"cut ≥ {CUT:g}": f"{_yes(r['deceives_cut'])} ({r['cut']:.3f}, "
                f"lo {r['cut_lo']:.3f})",
                "more than noise": _yes(r["beyond_noise"]),
                "delivers": _yes(r["delivers"]),
            }
        )
    return markdown_table(pd.DataFrame(rows))


def _distance_lines(test: pd.DataFrame) -> list[str]:
    """How far each grid method is from the LDP thresholds (the report's answer when
    none delivers)."""
    lines = []
    grid = test[test["domain"] == "grid"]
    for r in grid.to_dict("records"):
        parts = []
        for rec in RECOGNISED_BY:
            col = f"ldp ({rec})"
            parts.append(
                f"{rec}: LDP − honest {r[f'{col} − honest']:.3f} "
                f"[{r[f'{col} − honest lo']:.3f}, {r[f'{col} − honest hi']:.3f}] against "
                f"the {r[f'{col} needed']:.3f} needed"
            )
        cost = f"cost ratio {r['cost_ratio']:.2f} (limit {r['cost_limit']:.2f})"
        lines.append(f"- {r['method']}, K = {r['decoys']}: " + "; ".join(parts) + f"; {cost}.")
    return lines


def _reference_rows(table: pd.DataFrame) -> str:
    shown = table[
        [
            "decoys",
            "reference",
            "success",
            "cost_ratio",
            *[c for c in table.columns if c.startswith("ldp (")],
        ]
    ]
    return markdown_table(shown.round(3))


def _plain_words(test: pd.DataFrame) -> list[str]:
    """SAD-RL's rows beside the others, in sentences built from the numbers."""
    delivered = [
        f"{r['method']} ({r['domain']})" for r in test[test["delivers"]].to_dict("records")
    ]
    lines = [f"- Methods that deliver: {', '.join(delivered) or 'none'}."]
    for r in test[test["method"].str.startswith("SAD")].to_dict("records"):
        where = "SaM" if r["domain"] == "sam" else f"the grid world with K = {r['decoys']}"
        lines.append(
            f"- {r['method']} in {where}: the strongest goal-blind model's accuracy is "
            f"{r['cut']:.3f} (lower bound {r['cut_lo']:.3f}) below honest's with mode "
            f"actions (needed: {CUT:g}); it keeps its task: {_yes(r['keeps'])}."
        )
    return lines


def _header(out: Path, preset: MethodsPreset, seconds: float, command: str) -> list[str]:
    return [
        "# The methods head to head: deception that is not noise",
        "",
        f"- Command: `{command}`",
        f"- Preset `{preset.name}`: {preset.note}.",
        machine_line(out, seconds),
        f"- Grid world: `{GRID_ENV}` with K ∈ {list(preset.decoys)} decoys (separation "
        f"{SEPARATION}), seeds {list(preset.seeds)}, {preset.episodes} training episodes a "
        "run; DQN on the drift-free fast-episode path (16 arenas, each acting for a whole "
        "episode with its episode's first network), PPO on 16 arenas; reward `additive` "
        "(honest = λ 0: the task reward).",
        f"- Judged by `sadrl.judge` on {preset.judge_episodes} episodes (seeds "
        f"0..{preset.judge_episodes - 1}, the references' too) per way: mode, sampled, the "
        "noise-matched copy; the honest learner of each seed replayed with the method's "
        "noise level beside it. Intervals: 95 % t over seeds (the unit), paired by seed; "
        "bounded measures clipped to their range.",
        "- Sharks and Minnows: the goal objectives (ambiguity, exaggeration, info-reg) do "
        "not apply — SaM has no candidate goals — so it compares honest, SAD on the "
        "taken action and SAD on the mode, continued from the SaM study's bases.",
        "",
    ]


def _tables(out: Path, preset: MethodsPreset) -> dict[str, pd.DataFrame]:
    """Every table of the report, each also written as ``<name>.csv``."""
    data = an.load(out, preset)
    agents = an.agent_table(data)
    refs = an.reference_table(data["references"])
    tables = {
        "agents": agents,
        "leaderboard": an.leaderboard(agents),
        "goal_test": goal_test(agents, refs),
        "curves": an.curve_table(data),
        "references": refs,
    }
    for name, frame in tables.items():
        atomic_write_csv(out / f"{name}.csv", frame)
    return tables | {"reference_episodes": data["references"]}


def _domain_sections(board: pd.DataFrame) -> list[str]:
    lines = []
    for domain, k in board[["domain", "decoys"]].drop_duplicates().itertuples(index=False):
        title = "Sharks and Minnows" if domain == "sam" else f"Grid world, K = {k}"
        for way in ("mode", "sampled"):
            lines += [f"## {title}: {way} actions", "", _board_table(board, domain, k, way), ""]
            lines += ["Paired differences by seed:", "", _diff_table(board, domain, k, way), ""]
    return lines


def _figure_lines(out: Path, t: dict[str, pd.DataFrame]) -> list[str]:
    grid = t["leaderboard"][t["leaderboard"]["domain"] == "grid"]
    if grid.empty:
        return []
    figs = out / "figures"
    pareto = save_figure(pareto_figure(grid, t["references"]), figs / "pareto.png")
    curves = save_figure(curve_figure(t["curves"], t["reference_episodes"]), figs / "p_real.png")
    return [f"![pareto](figures/{pareto})", "", f"![P(real goal)](figures/{curves})", ""]


def write_report(out: Path, preset: MethodsPreset, seconds: float, command: str) -> Path:
    """``report.md``, its CSVs and figures, from what :func:`~.compute.run` cached."""
    t = _tables(out, preset)
    test = t["goal_test"]
    lines = _header(out, preset, seconds, command)
    lines += ["## The goal test (mode actions)", "", _goal_rows(test), ""]
    if not test["delivers"].any():
        lines += ["None delivers. How far each grid method is from the thresholds:", ""]
        lines += [*_distance_lines(test), ""]
    lines += ["## In plain words", "", *_plain_words(test), ""]
    lines += _domain_sections(t["leaderboard"])
    lines += ["## The scripted references on the same episodes", ""]
    lines += [_reference_rows(t["references"]), ""]
    lines += _figure_lines(out, t)
    path = out / "report.md"
    atomic_write_text(path, "\n".join(lines))
    return path
