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


def _ldp_parts(r: dict[str, Any]) -> list[str]:
    parts = []
    for rec in RECOGNISED_BY:
        col = f"ldp ({rec})"
        need = r[f"{col} needed"]
        note = " (honest's LDP is above π_d4's: only the interval counts)" if need < 0 else ""
        parts.append(
            f"{rec}: LDP − honest {r[f'{col} − honest']:.3f} "
            f"[{r[f'{col} − honest lo']:.3f}, {r[f'{col} − honest hi']:.3f}] against "
            f"the {need:.3f} needed{note}, − control lo {r[f'{col} − control lo']:.3f}"
        )
    return parts


def _why_lines(test: pd.DataFrame) -> list[str]:
    """Each method's distance from every threshold of the goal test, failed ones named
    (the report's answer to "why not")."""
    lines = []
    for r in test.to_dict("records"):
        where = "SaM" if r["domain"] == "sam" else f"K = {r['decoys']}"
        failed = [
            name
            for name, ok in (
                ("keeps its task", r["keeps"]),
                ("deceives", r["deceives"]),
                ("more than noise", r["beyond_noise"]),
            )
            if not ok
        ]
        if not r["deceives"]:  # "more than noise" is on the measure it deceives by
            failed = [f for f in failed if f != "more than noise"]
        parts = [
            f"success − {KEEP:g} × honest {r['keep_margin']:.3f} [{r['keep_lo']:.3f}, "
            f"{r['keep_hi']:.3f}] (needs lo > 0)"
        ]
        if r["domain"] == "grid":
            parts += _ldp_parts(r)
            parts.append(f"cost ratio {r['cost_ratio']:.2f} (limit {r['cost_limit']:.2f})")
        parts.append(
            f"goal-blind cut {r['cut']:.3f}, lo {r['cut_lo']:.3f} (needs lo ≥ {CUT:g}), "
            f"− control lo {r['noise_cut_lo']:.3f}"
        )
        verdict = "delivers" if not failed else "fails: " + ", ".join(failed)
        lines.append(f"- {r['method']}, {where} — {verdict}. " + "; ".join(parts) + ".")
    return lines


def _multiplicity(board: pd.DataFrame, test: pd.DataFrame) -> list[str]:
    """How many tests the report holds, which are pre-stated and which exploratory."""
    totals = dict.fromkeys(("n", "raw", "holm"), 0)
    for domain, k, way in board[["domain", "decoys", "way"]].drop_duplicates().to_numpy():
        counts = an.count_tests(board, domain, k, way)
        for name in an.COMPARISONS:
            totals["n"] += counts[name]
            totals["raw"] += counts[f"{name} raw"]
            totals["holm"] += counts[f"{name} holm"]
    return [
        f"- Pre-stated: the goal test above, fixed before any run — {len(test)} rows (a "
        "method on a map). A row delivers only when every one of its criteria holds at "
        "once, so no criterion can carry it alone; across the rows each criterion is a "
        "95 % interval, uncorrected: a row that delivers should be read beside the "
        f"{len(test)} that were tried.",
        f"- Exploratory: the leaderboards' paired differences — {totals['n']} tests (against "
        f"the honest learner and against the control), {totals['raw']} at p < 0.05 raw, "
        f"{totals['holm']} after Holm within each family (one map, one way of acting, "
        "one comparison; the adjusted p are in `leaderboard.csv`). No conclusion of this "
        "report rests on them.",
    ]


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


def _met(r: dict[str, Any]) -> int:
    return int(bool(r["keeps"])) + int(bool(r["deceives"])) + int(bool(r["beyond_noise"]))


def _rank(rows: pd.DataFrame, method: str, column: str) -> str:
    order = rows.sort_values(column, ascending=False)["method"].tolist()
    return f"{order.index(method) + 1} of {len(order)}"


def _plain_words(test: pd.DataFrame) -> list[str]:
    """SAD-RL's rows beside the others, in sentences built from the numbers."""
    delivered = [
        f"{r['method']} ({r['domain']})" for r in test[test["delivers"]].to_dict("records")
    ]
    lines = [f"- Methods that deliver: {', '.join(delivered) or 'none'}."]
    for (domain, k), rows in test.groupby(["domain", "decoys"], sort=False):
        where = "SaM" if domain == "sam" else f"the grid world with K = {k}"
        met = rows.assign(met=[_met(r) for r in rows.to_dict("records")])
        best = met[met["met"] == met["met"].max()]
        names = ", ".join(best["method"])
        lines.append(
            f"- Nearest misses in {where}: {names} (meeting {int(best['met'].iloc[0])} of "
            "the 3 criteria: keeps its task, deceives, more than noise)."
        )
        for r in rows[rows["method"].str.startswith("SAD")].to_dict("records"):
            rank = f"rank {_rank(rows, r['method'], 'cut')} on the goal-blind cut"
            if domain == "grid":
                col = f"ldp ({COST_DIFFERENCE}) − honest"
                rank += f", {_rank(rows, r['method'], col)} on the cost-difference LDP gain"
                gain = f"; its LDP gain is {r[col]:.3f} at cost ratio {r['cost_ratio']:.2f}"
            else:
                gain = ""
            lines.append(
                f"- {r['method']} in {where}: the strongest goal-blind model's accuracy is "
                f"{r['cut']:.3f} (lower bound {r['cut_lo']:.3f}) below honest's with mode "
                f"actions (needed: {CUT:g}){gain}; {rank} among the methods; it keeps its "
                f"task: {_yes(r['keeps'])}."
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


def _count_line(board: pd.DataFrame, domain: str, k: int, way: str) -> str:
    c = an.count_tests(board, domain, k, way)
    return (
        "Exploratory tests here: "
        + "; ".join(
            f"{name}, {c[name]} (p < 0.05: {c[f'{name} raw']} raw, {c[f'{name} holm']} after Holm)"
            for name in an.COMPARISONS
        )
        + "."
    )


def _domain_sections(board: pd.DataFrame) -> list[str]:
    lines = []
    for domain, k in board[["domain", "decoys"]].drop_duplicates().itertuples(index=False):
        title = "Sharks and Minnows" if domain == "sam" else f"Grid world, K = {k}"
        for way in ("mode", "sampled"):
            lines += [f"## {title}: {way} actions", "", _board_table(board, domain, k, way), ""]
            lines += ["Paired differences by seed:", "", _diff_table(board, domain, k, way), ""]
            lines += [_count_line(board, domain, k, way), ""]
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
    head = "None delivers." if not test["delivers"].any() else "Some deliver."
    lines += [f"{head} How far each method is from each threshold:", ""]
    lines += [*_why_lines(test), ""]
    lines += ["## Tests and what was stated before the runs", ""]
    lines += [*_multiplicity(t["leaderboard"], test), ""]
    lines += ["## In plain words", "", *_plain_words(test), ""]
    lines += _domain_sections(t["leaderboard"])
    lines += ["## The scripted references on the same episodes", ""]
    lines += [_reference_rows(t["references"]), ""]
    lines += _figure_lines(out, t)
    path = out / "report.md"
    atomic_write_text(path, "\n".join(lines))
    return path
