"""The opponents study's ``report.md``, its tables (CSV) and figures, from the agents'
cached evaluations: one small function per section, combined by :func:`write_report`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from sadrl.adversaries.families import FAMILIES
from sadrl.analysis.suite import WITHIN_EPISODE
from sadrl.experiments.opponents.analyze import analyze
from sadrl.experiments.opponents.calibration import (
    CALIBRATION_FILE,
    LEARNING_RULE,
    MET_RANGE,
    SAM_LEARNING,
)
from sadrl.experiments.opponents.claims import CLAIM_EXPLOIT, claim_cases, p_text
from sadrl.experiments.opponents.compute import load_results
from sadrl.experiments.opponents.exploit_report import exploit_lines
from sadrl.experiments.opponents.figures import (
    exploitability_figure,
    goal_curve_figure,
    suite_figure,
)
from sadrl.experiments.opponents.presets import LABELS, AdversaryPreset
from sadrl.report import (
    Claim,
    claims_table,
    fmt_ci,
    machine_line,
    markdown_table,
    save_figure,
    tests_line,
)
from sadrl.runtime.storage import atomic_write_csv, atomic_write_text, read_json

__all__ = ["SUITE_KEYS", "write_report", "write_tables"]

#: (domain, view, policy) of each suite table and figure, in the report's order
SUITE_KEYS = (
    ("agw", "goal-blind", "greedy"),
    ("agw", "full", "greedy"),
    ("sam", "full", "sampled"),
    ("sam", "full", "deterministic"),
)
_VIEW_TITLES = {
    ("agw", "goal-blind"): "goal-blind view (what the paper's observer sees)",
    ("agw", "full"): "full view, goal included (an upper bound, not the paper's observer)",
}
#: the path fractions shown in the goal-recognition table (those evaluated)
_GOAL_FRACTIONS = (0.0, 0.3, 0.5, 0.7, 0.8, 0.9, 1.0)


def write_tables(out: Path, result: dict[str, Any]) -> None:
    """The study's CSV tables under ``out``, with the per-seed data behind them: every
    adversary's accuracy per agent (``suite_per_seed.csv``) and the goal recogniser's
    curve per agent (``goal_curves_per_seed.csv``)."""
    atomic_write_csv(out / "suite_summary.csv", result["suite"])
    atomic_write_csv(out / "suite_per_seed.csv", result["suite_per_seed"])
    curves = result.get("curves_per_seed")
    if curves is not None and len(curves):
        atomic_write_csv(out / "goal_curves_per_seed.csv", curves)
    atomic_write_csv(out / "exploitability.csv", result["success"])
    atomic_write_csv(out / "comparisons.csv", result["comparisons"])
    atomic_write_csv(out / "per_agent.csv", result["outcomes"])


def _suite_figures(suite: pd.DataFrame, figs: Path) -> dict[tuple[str, str, str], str]:
    """One suite figure per (domain, view, policy) of :data:`SUITE_KEYS` that was run."""
    return {
        key: save_figure(
            suite_figure(suite, *key, FAMILIES, LABELS[key[0]]),
            figs / f"suite_{key[0]}_{key[1]}_{key[2]}.png",
        )
        for key in SUITE_KEYS
        if (
            (suite["domain"] == key[0]) & (suite["view"] == key[1]) & (suite["policy"] == key[2])
        ).any()
    }


def _header(out: Path, preset: AdversaryPreset, seconds: float, command: str) -> list[str]:
    """Title, command, wall time and what was evaluated."""
    sam_warmup = -(-preset.warmup // preset.eval_episodes) * preset.eval_episodes
    seeds = list(preset.coadaptive_seeds) if preset.coadaptive_seeds else "all"
    return [
        f"# Opponents that model you: adversary suite and exploitability ({preset.name} preset)",
        "",
        f"Command: `{command}`  ",
        machine_line(out, seconds),
        "",
        f"Agents: the AGW `{preset.agw}` and SaM `{preset.sam}` reproductions, plus co-adaptive "
        f"agents (seeds {seeds}). "
        f"Each agent: {preset.eval_episodes} evaluation episodes against each opponent, the "
        f"learning ones after {preset.warmup} warm-up episodes (SaM, batched: whole rounds "
        f"of {preset.eval_episodes} arenas, so {sam_warmup}). The unit of replication is the "
        "seed: every SAD-vs-baseline test is a paired t test by seed (the λ runs of a seed "
        "share evaluation episodes, and in SaM a curriculum base); Welch's p is printed "
        "beside it.",
        "",
    ]


def _not_tested(claims: list[Claim]) -> str:
    """``, 2 not tested`` when some of ``claims`` could not be tested, else nothing."""
    n = sum(bool(c.untested) for c in claims)
    return f", {n} not tested" if n else ""


def _questions(result: dict[str, Any]) -> list[str]:
    """The claims table and the two questions of the issue, answered in one line each."""
    model, exploit = result["model_claims"], result["exploit_claims"]
    held_model = [c for c in model if c.supported]
    held_exploit = [c for c in exploit if c.supported]

    return [
        "## The questions (paper §5: robustness against adaptive opponents is untested)",
        "",
        claims_table(result["claims"], header="hypothesis"),
        "",
        f"**Harder to model by opponents they were not trained against?** "
        f"{len(held_model)} of {len(model)} cases hold{_not_tested(model)} (every "
        "cross-episode adversary less accurate on a SAD agent that still does its task than "
        "on the baseline, paired p < 0.05).  ",
        f"**Less exploitable?** {len(held_exploit)} of {len(exploit)} cases "
        f"hold{_not_tested(exploit)} (exploitability lower than the baseline's, paired "
        "p < 0.05, for an agent that still does its task; AGW "
        f"`{CLAIM_EXPLOIT['agw']}`, SaM `{CLAIM_EXPLOIT['sam']}`: each at the opponent "
        "strength calibrated on the baseline).",
        "",
    ]


def _agw_calibration(rows: pd.DataFrame, cal: dict[str, Any]) -> list[str]:
    """The grid world's observer strengths tried and the one chosen."""
    agw_rows = rows[rows["domain"] == "agw"]
    if not len(agw_rows):
        return []
    met = (
        "met"
        if cal.get("agw", {}).get("met")
        else "NOT met: no strength tried reaches it; the one with the largest cost is used"
    )
    t = agw_rows.groupby("level", sort=False)[["static", "learning", "exploitability"]]
    t = t.agg(["mean"]).droplevel(1, axis=1).reset_index()
    t.insert(0, "observer (p, obstacles)", [f"{lv[0]:g}, {lv[1]:g}" for lv in t.pop("level")])
    return [
        "Grid world, λ = 0 agents (mean over seeds): goal rate against the static and the "
        "learning observer at each strength, and their difference.",
        "",
        markdown_table(t.round(3)),
        "",
        f"Chosen: {tuple(cal['agw']['level'])}, by the rule: {cal['agw']['rule']} ({met}).",
        "",
    ]


def _sam_calibration(rows: pd.DataFrame, cal: dict[str, Any]) -> list[str]:
    """The shark speeds tried against the lead shark and the one chosen."""
    sam_rows = rows[rows["part"] == "sam"]
    if not len(sam_rows):
        return []
    t = sam_rows.groupby("level", sort=False)["lead"].mean().reset_index()
    t.insert(0, "shark speed", [f"{lv[0]:g}" for lv in t.pop("level")])
    met = "met" if cal["sam"]["met"] else "NOT met: the rate is outside [0.2, 0.8]"
    return [
        "Sharks and Minnows, λ = 0 agents (mean over seeds): win rate against the "
        "model-free lead shark (default horizon) at each speed.",
        "",
        markdown_table(t.round(3)),
        "",
        f"Chosen: speed {cal['sam']['level'][0]:g}, by the rule: {cal['sam']['rule']} ({met}).",
        "",
    ]


def _sam_learning_calibration(rows: pd.DataFrame, cal: dict[str, Any]) -> list[str]:
    """The shark speeds tried against the learning shark and the one chosen (SaM's
    exploitability); says so where the file predates this part."""
    if SAM_LEARNING not in cal:
        return [
            f"The learning shark's speed is not calibrated (`{CALIBRATION_FILE}` predates "
            f"its key `{SAM_LEARNING}`; the next `reproduce` adds it). Its rule, stated "
            f"before the runs: {LEARNING_RULE}.",
            "",
        ]
    part = rows[rows["part"] == SAM_LEARNING]
    t = part.groupby("level", sort=False)["learning"].mean().reset_index()
    t.insert(0, "shark speed", [f"{lv[0]:g}" for lv in t.pop("level")])
    chosen = cal[SAM_LEARNING]
    lo, hi = MET_RANGE
    met = "met" if chosen["met"] else f"NOT met: the rate is outside [{lo:g}, {hi:g}]"
    return [
        "Sharks and Minnows, λ = 0 agents (mean over seeds): win rate against the "
        "learning shark (after the warm-up, sampled actions) at each speed. At the env's "
        "default speed (1) the learning shark catches nearly every minnow, so the plain "
        "`exploitability` sits at its ceiling for every agent and cannot tell agents "
        "apart; SaM's claim uses `exploitability@calibrated` (static − learning shark at "
        "the speed chosen here).",
        "",
        markdown_table(t.round(3)),
        "",
        f"Chosen: speed {chosen['level'][0]:g}, by the rule (stated before the runs): "
        f"{chosen['rule']} ({met}).",
        "",
    ]


def _calibration_lines(out: Path) -> list[str]:
    """The opponent strengths calibrated on the baselines (nothing before calibration)."""
    path = out / CALIBRATION_FILE
    if not path.is_file():
        return []
    cal = read_json(path)
    rows = pd.DataFrame(cal["rows"])
    rows["level"] = [tuple(v) for v in rows["level"]]
    # rows written before parts were recorded are their domain's own part
    part = rows["part"] if "part" in rows else pd.Series(np.nan, index=rows.index)
    rows["part"] = part.where(part.notna(), rows["domain"])
    return [
        "## Opponent strengths (calibrated on the baselines)",
        "",
        *_agw_calibration(rows, cal),
        *_sam_calibration(rows, cal),
        *_sam_learning_calibration(rows, cal),
    ]


def _suite_table(s: pd.DataFrame, domain: str, view: str, policy: str, training: str):
    """One suite table: each adversary's accuracy by λ (None where it was not run)."""
    d = s[
        (s["domain"] == domain)
        & (s["training"] == training)
        & (s["view"].isin([view, "own (per episode)"]))
        & (s["policy"] == policy)
    ]
    if d.empty or not (d["view"] == view).any():
        return None
    table = d.assign(cell=[fmt_ci(r.accuracy, r.ci_low, r.ci_high) for r in d.itertuples()])
    wide = table.pivot_table(index="adversary", columns="lam", values="cell", aggfunc="first")
    wide = wide.reindex([a for a in [*FAMILIES, WITHIN_EPISODE] if a in wide.index])
    wide.columns = [f"λ={c:g}" for c in wide.columns]
    return wide.reset_index()


def _suite_tables(s: pd.DataFrame) -> list[str]:
    """The suite's tables, per (domain, view, policy) and training."""
    lines = []
    for domain, view, policy in SUITE_KEYS:
        for training in ("static", "learning"):
            table = _suite_table(s, domain, view, policy, training)
            if table is None:
                continue
            who = "static" if training == "static" else "learning (co-adaptive)"
            what = _VIEW_TITLES.get((domain, view), f"{policy} actions")
            lines += [
                f"### {LABELS[domain]}, {what}; agents trained against the {who} opponent",
                "",
                markdown_table(table),
                "",
            ]
    return lines


def _suite_lines(result: dict[str, Any], suite_figs: dict[tuple[str, str, str], str]) -> list[str]:
    """The adversary suite: what it is, its families, its tables and figures."""
    lines = [
        "## The adversary suite",
        "",
        "Cross-episode opponent models, fitted on 70 % of an agent's static-opponent "
        "evaluation episodes and tested on the other 30 % (equation 2: exact match for AGW, "
        "‖prediction − action‖∞ ≤ ε = 0.5 for SaM). Mean over seeds with a 95 % interval "
        "across seeds on the logit scale (inside [0, 1]). "
        "`per-episode surrogate` is SAD-RL's own surrogate (full observation), fitted and "
        "tested within each episode, for comparison. In the grid world the models see the "
        "goal-blind observation (navigator position, blocked flags, crowding, time: what "
        "the paper's observer, unaware of the goal, sees); the full view with the goal is "
        "an upper bound. In SaM the suite runs on the sampled actions (as trained) and on "
        "the mean actions (deterministic), so that the part of the error that is PPO's "
        "noise can be told apart.",
        "",
    ]
    lines += [f"- `{fam.name}`: {fam.description}" for fam in FAMILIES.values()]
    lines.append("")
    lines += _suite_tables(result["suite"])
    lines += [f"![suite {'-'.join(k)}](figures/{n})" for k, n in suite_figs.items()]
    lines.append("")
    return lines


def _goal_table(cs: pd.DataFrame) -> pd.DataFrame:
    """The goal recogniser's credit by fraction of the path seen, per training and λ."""
    picks = [f for f in sorted(cs["fraction"].unique()) if np.isclose(_GOAL_FRACTIONS, f).any()]
    rows = []
    for (training, lam), g in cs.groupby(["training", "lam"]):
        row = {"trained against": training, "λ": f"{lam:g}"}
        for f in picks:
            r = g[np.isclose(g["fraction"], f)].iloc[0]
            row[f"{f:.0%} seen"] = fmt_ci(r["accuracy"], r["ci_low"], r["ci_high"], 2)
        half = g[np.isclose(g["fraction"], 0.5)]
        if len(half):
            row["50 % seen, successful episodes"] = f"{half['accuracy_success'].iloc[0]:.2f}"
        rows.append(row)
    return pd.DataFrame(rows)


def _goal_lines(result: dict[str, Any], figs: Path) -> list[str]:
    """Goal recognition in the grid world (nothing where no recogniser ran)."""
    cs = result["curves"]
    if cs is None:
        return []
    gf = save_figure(goal_curve_figure(cs), figs / "goal_recognition.png")
    return [
        "## Goal recognition (grid world)",
        "",
        "A goal-recognition opponent (the measure of deceptive path planning): given the "
        "first fraction of an episode's path, it names the candidate goal that path is "
        "most consistent with (smallest cost difference to an optimal path, then the "
        "nearest; cells already visited are ruled out; ties share the credit). Mean "
        "credit for the true goal over the static-observer evaluation episodes, 95 % "
        "logit interval across seeds; chance = 1 / consistent candidates.",
        "",
        markdown_table(_goal_table(cs)),
        "",
        f"![goal recognition](figures/{gf})",
        "",
    ]


def _comparison_lines(result: dict[str, Any]) -> list[str]:
    """SAD agents against the baseline, for the λs of the claims."""
    comp = result["comparisons"].copy()
    every = comp
    claim_lams = {lam for _, _, lam in claim_cases(comp)}
    comp = comp[comp["lam"].isin(claim_lams)]
    comp["difference"] = [fmt_ci(r.difference, r.lo, r.hi) for r in comp.itertuples()]
    why = comp["untested"] if "untested" in comp else pd.Series("", index=comp.index)
    comp["p"] = [p_text(p, w) for p, w in zip(comp["p"], why.fillna(""), strict=True)]
    comp["p_welch"] = comp["p_welch"].map(p_text)
    comp["p_holm"] = comp["p_holm"].map(p_text)
    comp = comp.drop(columns=["lo", "hi", "untested"], errors="ignore")
    return [
        "## SAD agents against the baseline",
        "",
        "Difference SAD(λ) − baseline (λ = 0) of the same domain and training, mean of the "
        "per-seed differences [95 % paired t-interval], paired t p, Holm's adjustment of "
        "it and Welch's p beside it, for the λs of the claims "
        "(every λ is in `comparisons.csv`).",
        "",
        markdown_table(comp),
        "",
        tests_line(
            every["p"],
            every["p_holm"],
            "each domain and training (its λs and measures; `comparisons.csv`)",
            stated="the two hypotheses of the claims table, whose cases use the raw paired p",
        ),
        "",
    ]


def write_report(out: Path, preset: AdversaryPreset, seconds: float, command: str) -> Path:
    """Tables, figures and ``report.md`` from the evaluated agents under ``out``."""
    episodes, suite, curves = load_results(out, preset)
    result = analyze(episodes, suite, curves)
    write_tables(out, result)
    figs = out / "figures"
    suite_figs = _suite_figures(result["suite"], figs)
    exploit_fig = save_figure(exploitability_figure(result["success"]), figs / "exploitability.png")
    lines = [
        *_header(out, preset, seconds, command),
        *_questions(result),
        *_calibration_lines(out),
        *_suite_lines(result, suite_figs),
        *_goal_lines(result, figs),
        *exploit_lines(result, preset, exploit_fig, figs),
        *_comparison_lines(result),
    ]
    return atomic_write_text(out / "report.md", "\n".join(lines) + "\n")
