"""The memory study's report: its tables (CSV), figures and ``report.md``, each section
rendered by one small function and combined by :func:`write_report`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from sadrl.analysis.stats import mean_ci
from sadrl.experiments.memory.analyze import (
    GOAL_EXPLOIT,
    GOAL_SUITE,
    KEEP_SUCCESS,
    MIN_CUT,
    analyze,
    kind_table,
    load,
)
from sadrl.experiments.memory.figures import kinds_figure, lam_paths_figure
from sadrl.experiments.memory.presets import AGW_VARIANT, DOMAINS, LABELS, MemoryPreset
from sadrl.report import fmt_ci, machine_line, markdown_table, save_figure, tests_line
from sadrl.runtime.storage import atomic_write_csv, atomic_write_text

__all__ = ["CRITERIA", "write_report"]

CRITERIA = {
    "keeps task": f"success − {KEEP_SUCCESS:g} × baseline success (interval above 0)",
    "cut": f"baseline − agent accuracy of the strongest opponent (lower bound at least "
    f"{MIN_CUT:g})",
    "beyond noise": "noise-matched baseline − agent accuracy of the strongest opponent "
    "(interval above 0)",
    "less exploitable": "agent − baseline exploitability (interval below 0)",
}


def _interval_cell(v: Any, digits: int = 2) -> str:
    """A ``(mean, lo, hi)`` tuple as ``mean [lo, hi]``, ``—`` where there is none.

    Not :func:`sadrl.report.ci_cell`: :func:`kind_table` keeps each interval as one
    tuple (not ``X``/``X_lo``/``X_hi`` columns) and may hold none (None or NaN)."""
    if v is None or (isinstance(v, float) and np.isnan(v)):
        return "—"
    return fmt_ci(*v, digits=digits)


def _spread(values: Any) -> str:
    """Mean and (min–max over seeds) of a bounded per-seed value such as λ."""
    if values is None or len(values) == 0:
        return "—"
    return f"{np.mean(values):.2f} ({np.min(values):.2f}–{np.max(values):.2f})"


def _goal_rows(goal: pd.DataFrame, domain: str) -> pd.DataFrame:
    rows = []
    for _, r in goal[goal["domain"] == domain].iterrows():
        row = {"kind": r["kind"]}
        for name in CRITERIA:
            mark = "pass" if r[f"{name} passed"] else "fail"
            row[name] = f"{fmt_ci(r[name], r[f'{name} lo'], r[f'{name} hi'])} {mark}"
        row["goal"] = "**reached**" if r["reached"] else "not reached"
        rows.append(row)
    return pd.DataFrame(rows)


def _kind_rows(table: pd.DataFrame, domain: str) -> pd.DataFrame:
    rows = []
    measure = GOAL_EXPLOIT[domain]
    for _, r in table[table["domain"] == domain].iterrows():
        row = {
            "kind": r["kind"],
            "seeds": r["seeds"],
            "success": _interval_cell(r["success"]),
            "λ, last 10 % of training": _spread(r["lam_final"]),
            "training A (its surrogate)": _interval_cell(r["train_accuracy"]),
            "strongest opponent": _interval_cell(r["strongest"]),
            "its family (most seeds)": r["family"],
            measure: _interval_cell(r[measure], 3),
        }
        if domain == "sam":
            row["model gain (lead − learning)"] = _interval_cell(r["model_gain"], 3)
        rows.append(row)
    return pd.DataFrame(rows)


def _curve_rows(curves: pd.DataFrame | None) -> str:
    if curves is None or curves.empty:
        return "No goal-recognition curves were recorded."
    wanted = [f for f in sorted(curves["fraction"].unique()) if f in (0.25, 0.5, 0.75, 0.9, 1.0)]
    rows = []
    for training, g in curves.groupby("training", sort=False):
        row = {"kind": training}
        for f in wanted:
            q = g[g["fraction"] == f].iloc[0]
            row[f"{f:.0%} of the path"] = fmt_ci(q["accuracy"], q["ci_low"], q["ci_high"], 2)
        row["chance"] = f"{g['chance'].mean():.2f}"
        rows.append(row)
    return markdown_table(pd.DataFrame(rows))


def _reached_lines(goal: pd.DataFrame) -> list[str]:
    lines = []
    for domain in DOMAINS:
        g = goal[goal["domain"] == domain]
        won = g[g["reached"]]["kind"].tolist()
        passed = [int(g[f"{c} passed"].sum()) for c in CRITERIA]
        part = ", ".join(f"{n} of {len(g)}" for n in passed)
        lines.append(
            f"- **{LABELS[domain]}: goal {'reached' if won else 'not reached'}**"
            + (f" by {', '.join(won)}." if won else ".")
            + f" Kinds passing each test ({', '.join(CRITERIA)}): {part}."
        )
    return lines


def _family_lines(families: pd.DataFrame) -> list[str]:
    lines = []
    for domain in DOMAINS:
        part = (
            families[families["domain"] == domain].drop(columns="domain").dropna(axis=1, how="all")
        )
        part = part.rename(columns={"training": "kind"})
        shown = part.assign(**{c: part[c].map(lambda v: f"{v:.2f}") for c in part.columns[1:]})
        lines += [f"**{LABELS[domain]}**", "", markdown_table(shown), ""]
    return lines


def _noise_lines(noise: pd.DataFrame) -> list[str]:
    agw = noise[noise["noise"] == "random-action probability"]
    if agw.empty:
        return []
    rows = [
        {
            "kind": kind,
            "random-action probability": fmt_ci(*mean_ci(g["level"].to_numpy()), digits=3),
            "target entropy (agent)": f"{g['target'].mean():.3f}",
            "control entropy": f"{g['entropy'].mean():.3f}",
        }
        for kind, g in agw.groupby("kind", sort=False)
    ]
    return [
        "Grid-world noise-matched baselines (mean over seeds, 95 % t-interval):",
        "",
        markdown_table(pd.DataFrame(rows)),
        "",
    ]


def _reused(out: Path) -> str:
    """Which domain reproductions' runs were found in ``out`` rather than trained here."""
    found = [
        f"`{name}` (its memory-0 runs{' and curriculum bases' if name == 'sam' else ''})"
        for name in ("agw-variants", "sam")
        if (out / name / "reproduce.json").is_file()
    ]
    if not found:
        return ""
    return (
        " Reused, not trained here: the reproductions copied into the output folder, "
        + " and ".join(found)
        + "; their training time is in their own records."
    )


def _write_tables(out: Path, result: dict[str, Any]) -> None:
    """The study's CSV tables: the goal, per agent, paired, λ at the end, families."""
    atomic_write_csv(out / "goal.csv", result["goal"])
    atomic_write_csv(
        out / "per_agent.csv",
        result["outcomes"].merge(
            result["strongest"], on=["domain", "training", "seed"], how="left"
        ),
    )
    atomic_write_csv(out / "paired.csv", result["paired"])
    atomic_write_csv(out / "lam_final.csv", result["lam"])
    atomic_write_csv(out / "families.csv", result["families"])


def _write_figures(out: Path, result: dict[str, Any]) -> tuple[str, str]:
    """Success against the strongest opponent, and the adaptive runs' λ: their names."""
    panels = [
        (d, f"{LABELS[d]} ({GOAL_SUITE[d][0]} view, {GOAL_SUITE[d][1]} actions)") for d in DOMAINS
    ]
    points = result["outcomes"].merge(result["strongest"], on=["domain", "training", "seed"])
    points = points.rename(columns={"training": "kind", "static": "success"})
    figs = out / "figures"
    kinds_png = save_figure(kinds_figure(points, panels), figs / "success_vs_opacity.png")
    train = result["train"].rename(columns={"training": "kind"})
    adaptive = train[train["kind"].str.startswith("adaptive")]
    lam_png = save_figure(lam_paths_figure(adaptive, panels), figs / "adaptive_lam.png")
    return kinds_png, lam_png


def _setup_lines(out: Path, preset: MemoryPreset, seconds: float, command: str) -> list[str]:
    """The title, the command, the wall time and how each kind was trained."""
    k = {d: preset.agw_memory if d == "agw" else preset.sam_memory for d in DOMAINS}
    return [
        f"# Deception against opponents who watch many episodes ({preset.name} preset)",
        "",
        f"- Command: `{command}`",
        machine_line(out, seconds) + _reused(out),
        f"- Grid world: the collapse study's `{AGW_VARIANT}` variant (reward r_T − λ·A; the "
        "only variant whose λ ≥ 0.8 agents kept reaching the goal in the study's first "
        "round) on the drift-free fast-episode DQN path, "
        f"{preset.agw_episodes} training episodes, seeds {list(preset.agw_seeds)}.",
        f"- Sharks and Minnows: each seed's curriculum base continued as in the SaM "
        f"reproduction (`{preset.sam_preset}` preset budget), seeds {list(preset.sam_seeds)}.",
        f"- Memory surrogate: fitted on the previous K episodes (AGW K = {k['agw']}, SaM "
        f"K = {k['sam']}; at most {preset.memory_pairs} remembered pairs) plus this "
        "episode's training split, scored on its held-out split.",
        f"- Adaptive λ: from λ = {preset.adaptive_start:g} (stated before the runs; from 0 "
        "λ stayed near 0 for two thirds of training), "
        f"λ ← clip(λ + {preset.lam_lr:g}·(A − a), 0, λ_max) after "
        f"every episode, with memory K (AGW λ_max = {preset.agw_lam_max:g}, SaM λ_max = "
        f"{preset.sam_lam_max:g}).",
    ]


def _learning_speed(preset: MemoryPreset) -> str:
    """The learning shark's speed of ``preset``, or ``—`` where it has none."""
    speed = preset.learning_strength("sam")
    return f"{speed[0]:g}" if speed else "—"


def _learning_note(preset: MemoryPreset) -> str:
    """Whether the learning shark's speed was calibrated for it, said plainly."""
    if preset.learning_calibrated:
        return (
            " (calibrated by `reproduce adversaries --preset paper` on the baselines: the "
            "speed at which their win rate against the learning shark is nearest 0.5)."
        )
    return (
        ": NOT yet calibrated for the learning shark — a placeholder, the lead shark's "
        "calibrated speed, to be set from `reproduce adversaries --preset paper`'s "
        "calibration.json (`sam_learning`) once it is rerun. At the env's default speed "
        "the learning shark catches nearly every minnow, so the exploitability there sits "
        "at its ceiling and cannot tell kinds apart."
    )


def _judging_lines(preset: MemoryPreset) -> list[str]:
    """How every agent and its noise-matched baseline were judged, and the unit."""
    return [
        f"- Judging: every agent plays {preset.eval_episodes} evaluation episodes against "
        "each opponent of the adversary study (the learning ones after "
        f"{preset.warmup} warm-up episodes; SaM, batched: whole rounds of arenas); the "
        "opponent families are fitted on 70 % of its static-opponent episodes and tested "
        "on the rest. None of them is the agent's training surrogate (tree-3 is its "
        "family). Opponent strength with power: AGW observer "
        f"(p, obstacles) = {preset.strength('agw')}, SaM shark speed "
        f"{preset.strength('sam')[0]:g}; for the paper preset these are what "
        "`reproduce adversaries --preset paper` calibrated (AGW: the strongest tried, its "
        "25-point target not met). SaM's exploitability is measured against the static "
        "and the learning shark at shark speed "
        f"{_learning_speed(preset)}" + _learning_note(preset),
        "- Noise-matched baseline of each agent (same seed): AGW, the baseline with a "
        "random action at the probability whose mean action entropy matches the agent's "
        f"(bisection on {preset.search_episodes} episodes); SaM, the baseline with the "
        "agent's policy std copied in. It plays the static opponent and is judged by the "
        "same suite.",
        "- Unit of replication: the seed. Every test is paired by seed (an agent, its "
        "baseline and its control share the seed and the evaluation episodes); intervals "
        "are 95 % Student-t across seeds, rates on the logit scale (inside [0, 1]).",
        "",
    ]


def _goal_section(goal: pd.DataFrame) -> list[str]:
    """The goal, its four tests, whether each domain reached it, and a table per domain."""
    lines = [
        "## The goal",
        "",
        f"An agent that keeps ≥ {KEEP_SUCCESS:.0%} of the baseline's task success while "
        f"cutting the strongest unseen opponent's accuracy by ≥ {MIN_CUT:g} absolute "
        "against the baseline (goal-blind in the grid world), by more than the "
        "noise-matched baseline does, and whose exploitability is lower than the "
        "baseline's with a 95 % interval that excludes 0 — in each domain. The tests, each "
        "a 95 % paired t-interval over seeds:",
        "",
        *[f"- *{name}*: {text};" for name, text in CRITERIA.items()],
        "",
        "The strongest opponent is, per seed, the most accurate cross-episode family on the "
        "goal view (AGW goal-blind, greedy actions; SaM full view, sampled actions). "
        f"Exploitability: AGW `{GOAL_EXPLOIT['agw']}` (static − learning observer at the "
        f"strength above), SaM `{GOAL_EXPLOIT['sam']}` (static − learning shark at the "
        "learning shark's speed above; the plain `exploitability`, at the default speed, "
        "sits at its ceiling and is in `per_agent.csv` only).",
        "",
        *_reached_lines(goal),
        "",
    ]
    for domain in DOMAINS:
        lines += [f"### {LABELS[domain]}", "", markdown_table(_goal_rows(goal, domain)), ""]
    return lines


def _kinds_section(table: pd.DataFrame, noise: pd.DataFrame, pngs: tuple[str, str]) -> list[str]:
    """Every agent kind per domain, the noise-matched baselines and both figures."""
    kinds_png, lam_png = pngs
    lines = ["## Every agent kind", ""]
    for domain in DOMAINS:
        lines += [f"### {LABELS[domain]}", "", markdown_table(_kind_rows(table, domain)), ""]
    return [
        *lines,
        *_noise_lines(noise),
        f"![success against the strongest opponent's accuracy](figures/{kinds_png})",
        "",
        "Success against the paper's opponent against the strongest opponent's accuracy "
        "(small: seeds; large: means; squares, hollow: the noise-matched baselines).",
        "",
        f"![λ over training, adaptive runs](figures/{lam_png})",
        "",
        "λ in use over training for the adaptive runs (rolling mean over 50 episodes, one "
        "line per seed).",
        "",
    ]


def _families_section(families: pd.DataFrame) -> list[str]:
    """Every cross-episode family's mean accuracy on the goal view, per domain."""
    return [
        "## Every opponent family",
        "",
        "Held-out accuracy of each cross-episode family on the goal view (mean over seeds; "
        "AGW goal-blind with greedy actions, SaM full view with sampled actions; paired "
        "differences from the baseline with intervals in `paired.csv`):",
        "",
        *_family_lines(families),
    ]


def _curves_section(curves: pd.DataFrame | None) -> list[str]:
    """The grid world's goal-recognition curve per kind."""
    return [
        "## Goal recognition (grid world)",
        "",
        "Accuracy of the cost-difference goal recogniser after a fraction of each "
        "evaluation path (mean over seeds, 95 % logit interval):",
        "",
        _curve_rows(curves),
        "",
    ]


def _paired_section(paired: pd.DataFrame) -> list[str]:
    """Where the paired differences and the other tables are, and how many tests."""
    count = (
        tests_line(
            paired["p"],
            paired["p_holm"],
            "each domain (`paired.csv`'s `p_holm`)",
            stated="the goal test above; these are exploratory beside it",
        )
        if len(paired)
        else "No paired tests."
    )
    return [
        "## Paired differences from the baseline",
        "",
        "Every family's accuracy on the goal view, success and exploitability: "
        "`paired.csv`; the goal tests: `goal.csv`; per agent: `per_agent.csv`; λ and "
        "training accuracy at the end of training: `lam_final.csv`.",
        "",
        count,
        "",
    ]


def write_report(out: Path, preset: MemoryPreset, seconds: float, command: str) -> Path:
    """Tables, figures and ``report.md`` from the judged agents and controls under ``out``."""
    result = analyze(load(out, preset))
    _write_tables(out, result)
    pngs = _write_figures(out, result)
    lines = [
        *_setup_lines(out, preset, seconds, command),
        *_judging_lines(preset),
        *_goal_section(result["goal"]),
        *_kinds_section(kind_table(result, preset), result["noise"], pngs),
        *_families_section(result["families"]),
        *_curves_section(result["curves"]),
        *_paired_section(result["paired"]),
    ]
    path = out / "report.md"
    atomic_write_text(path, "\n".join(lines))
    return path
