"""The grid-world report: figures, ``summary.csv`` and ``report.md``, read only.

Each small function renders one table or section from the analysis; :func:`write_report`
reads what the sweep and :func:`~sadrl.experiments.agw.compute.finish` left under the
folder and puts the sections together.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from sadrl.analysis.objectives import objective_returns
from sadrl.analysis.stats import FINAL_FRACTION, RATE_DIFFERENCE, holm, mean_ci, paired_by_seed
from sadrl.experiments.agw.analyze import analyze, control_lams, load
from sadrl.experiments.agw.compute import RANDOM_FILE, configs
from sadrl.experiments.agw.figures import category_figure, objective_paths_figure, tradeoff_figure
from sadrl.experiments.agw.presets import ENV_ID, HORIZON, PATHS
from sadrl.experiments.agw.references import REFERENCE_FILE, reference_returns
from sadrl.experiments.controls import entropy_section, read_cached, read_controls
from sadrl.experiments.presets import Preset
from sadrl.report import (
    ci_cell,
    claims_table,
    fmt_ci,
    machine_line,
    markdown_table,
    save_figure,
    tests_line,
)
from sadrl.runtime.storage import atomic_write_text

__all__ = ["write_report"]

ROLL_WINDOW = 50  # Figure 3
PATH_WINDOW = 75  # Figure 5
PATH_LAMS = (0.0, 0.8, 1.0)


def _path_note(preset: Preset) -> str:
    """The report's line on a preset that trains on another path than the paper's."""
    if preset.path == "paper":
        return ""
    return f"\n  **Training path `{preset.path}`**: {PATHS[preset.path].note}."


def _summary_frame(result: dict[str, Any]) -> pd.DataFrame:
    """``summary.csv``: the final-training and evaluation summaries side by side."""
    table = result["final"].merge(
        result["eval"], on="lam", suffixes=("_final", "_eval"), how="outer"
    )
    table["good_and_deceptive"] = table["lam"].map(result["shares"]["good and deceptive"])
    return table


def _table_rows(result: dict[str, Any]) -> list[dict[str, Any]]:
    """The per-λ summary table's rows."""
    fin, ev = result["final"].set_index("lam"), result["eval"].set_index("lam")
    rows = []
    for lam, f in fin.iterrows():
        e = ev.loc[lam] if lam in ev.index else None
        rows.append(
            {
                "λ": f"{lam:g}",
                "seeds": int(f["n_seeds"]),
                "goal rate (final train)": ci_cell(f, "success", 2),
                "deception (final train)": ci_cell(f, "deception", 2),
                "goal rate (eval)": "" if e is None else ci_cell(e, "success", 2),
                "deception (eval)": "" if e is None else ci_cell(e, "deception", 2),
                "eval length": "" if e is None else f"{e['length']:.1f}",
                "good & deceptive": f"{result['shares'].loc[lam, 'good and deceptive']:.1%}",
            }
        )
    return rows


def _paired_tests(per_run: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Goal rate and deception of each λ > 0 against the baseline, paired by seed, with
    ``p_holm``: Holm-adjusted over all of them at once (one family: the table's tests)."""
    goal = paired_by_seed(per_run, "success", by="lam", baseline=0.0, bounds=RATE_DIFFERENCE)
    dec = paired_by_seed(per_run, "deception", by="lam", baseline=0.0, bounds=RATE_DIFFERENCE)
    both = pd.concat([goal, dec], keys=["goal", "deception"])
    both["p_holm"] = holm(both["p"].to_numpy(float))
    return both.loc["goal"], both.loc["deception"]


def _paired_rows(per_run: pd.DataFrame) -> list[dict[str, Any]]:
    """Each λ > 0 against the baseline on the evaluation episodes, paired by seed.

    The p cells are ``.2g`` as they are (``nan`` where undefined), not ``fmt_p``'s ``—``;
    a paired p the test could not give reads as its reason (``too few seeds``). The Holm
    columns adjust over the table's goal and deception tests together.
    """
    goal, dec = _paired_tests(per_run)
    rows = []
    for g, d in zip(goal.itertuples(), dec.itertuples(), strict=True):
        rows.append(
            {
                "λ": f"{g.lam:g}",
                "goal rate − baseline": fmt_ci(g.difference, g.lo, g.hi, 2),
                "paired p (goal)": g.untested or f"{g.p:.2g}",
                "Holm p (goal)": g.untested or f"{g.p_holm:.2g}",
                "deception − baseline": fmt_ci(d.difference, d.lo, d.hi, 3),
                "paired p (deception)": d.untested or f"{d.p:.2g}",
                "Holm p (deception)": d.untested or f"{d.p_holm:.2g}",
                "Welch p (deception)": f"{d.p_welch:.2g}",
                "seeds": g.n_pairs,
            }
        )
    return rows


def _paired_line(per_run: pd.DataFrame) -> str:
    """The paired table's multiplicity: its tests, raw and after Holm."""
    both = pd.concat(_paired_tests(per_run))
    return tests_line(
        both["p"],
        both["p_holm"],
        "the table (goal and deception together)",
        stated="the paper's claims above; this table's tests are exploratory beside them",
    )


def _header(
    preset: Preset,
    result: dict[str, Any],
    train: pd.DataFrame,
    *,
    out: Path,
    seconds: float,
    command: str,
) -> str:
    """The title and the list of what was run and how it is analysed."""
    lams = ", ".join(f"{x:g}" for x in preset.lams)
    return f"""# Adversarial Grid World: SAD-RL λ sweep with DQN

Reproduces paper §3.4 and §4.1 (Figures 3-5) with {len(preset.seeds)} seeds per λ.

- Command: `{command}`
- Preset `{preset.name}`: λ ∈ {{{lams}}}, seeds {list(preset.seeds)}; {preset.episodes}
  training and {preset.eval_episodes} evaluation episodes per model
  ({train["run_id"].nunique()} models, {len(train)} training episodes in all).
{machine_line(out, seconds)}
- Env: `{ENV_ID}` defaults (10 × 10, observer p = 0.15, 100-step limit).
  Reward: equation 1; surrogate: depth-3 entropy decision tree, 30 % of each episode held out.
- DQN (§3.4.4 plus our choices): MLP 64-64 ReLU, Adam lr 1e-3, ε-greedy 1 → 0.05 over the
  first 10 % of the step cap, buffer 50k, batch 64, γ 0.99, one update per 4 transitions, target
  update every 1000 steps, learning starts after 1000 steps.{_path_note(preset)}
- Evaluation: greedy policy on the same {preset.eval_episodes} episode seeds for every model.
- "Final" = the last {FINAL_FRACTION:.0%} of each run's training episodes. Intervals are 95 %
  across seeds (one value per seed; the seed is the unit of replication): goal rates and
  deception (in [0, 1]) on the logit scale (inside [0, 1]; each value moved off 0 and 1
  by half an episode), length and differences Student t. Tests between λs are paired by
  seed (all λ runs of a seed are evaluated on the same episodes); Welch's unpaired p is
  printed beside them. A test with fewer than 3 seeds, or no spread across them, gives no
  p: the report says "too few seeds" or "no variance" in its place, and a claim resting
  on it is "not tested".
- Deception threshold of Figure 4: an episode is deceptive when its deception exceeds the
  median over all training episodes of all models, {result["threshold"]:.3f};
  good = goal reached.
"""


def _baseline_section(result: dict[str, Any], rand: pd.DataFrame) -> str:
    """Does the λ = 0 baseline learn the task (beside a random navigator)?"""
    ev = result["eval"].set_index("lam")
    if 0.0 not in ev.index:
        text = "No λ = 0 run in this sweep."
    else:
        text = (
            f"The λ = 0 baseline reaches the goal in {ci_cell(ev.loc[0.0], 'success', 2)} of "
            "evaluation episodes (greedy policy; mean [95 % interval] over seeds); a random "
            f"navigator on the same {len(rand)} episodes reaches it in "
            f"{rand['success'].astype(float).mean():.2f}."
        )
    return f"## Does the baseline learn the task?\n\n{text}\n"


def _claims_section(result: dict[str, Any]) -> str:
    """The paper's three claims with a verdict each."""
    return f"## The paper's claims\n\n{claims_table(result['claims'])}\n"


def _summary_section(result: dict[str, Any]) -> str:
    """The per-λ summary and each λ against the baseline, paired by seed."""
    return f"""## Per-λ summary

{markdown_table(pd.DataFrame(_table_rows(result)))}

The numbers are in `summary.csv`.

Each λ against the baseline on the evaluation episodes (greedy policy), paired by seed
(difference [95 % paired interval, on the logit scale of [−1, 1] so it stays inside];
Holm's adjustment over the table's tests):

{markdown_table(pd.DataFrame(_paired_rows(result["per_run_eval"])))}

{_paired_line(result["per_run_eval"])}
"""


def _reference_section(preset: Preset, evals: pd.DataFrame, episodes: pd.DataFrame) -> str:
    """Equation-1 returns of scripted navigators (their evaluation ``episodes``) beside
    the agents' (see the collapse study, ``sadrl reproduce agw-variants``)."""
    refs = reference_returns(preset.lams, frame=episodes)
    rows = []
    for lam in preset.lams:
        row = {"λ": f"{lam:g}"}
        for _, r in refs[refs["lam"] == lam].iterrows():
            row[r["policy"]] = f"{r['return']:.1f}"
        agents = evals[evals["lam"] == lam]
        per_seed = [
            objective_returns(g, lam, "paper", HORIZON).mean() for _, g in agents.groupby("seed")
        ]
        mean, lo, hi = mean_ci(per_seed)
        row["DQN agents [95 % over seeds]"] = fmt_ci(mean, lo, hi, 1)
        rows.append(row)
    return f"""## Does DQN find what equation 1 pays for?

Mean equation-1 return on the evaluation episodes of scripted navigators (through the
same env and scorer) and of the trained agents. A λ where a scripted navigator earns
more than the agents is one where DQN did not find equation 1's optimum; the collapse
study (`sadrl reproduce agw-variants`) tests why.

{markdown_table(pd.DataFrame(rows))}
"""


def _figures(out: Path, train: pd.DataFrame, threshold: float) -> str:
    """Figures 3-5 saved under ``out/figures``, and the section that shows them."""
    figs = out / "figures"
    f3 = save_figure(
        tradeoff_figure(train, ROLL_WINDOW, FINAL_FRACTION), figs / "fig3_tradeoff.png"
    )
    f4 = save_figure(category_figure(train, threshold), figs / "fig4_categories.png")
    f5 = save_figure(objective_paths_figure(train, PATH_LAMS, PATH_WINDOW), figs / "fig5_paths.png")
    return f"""## Figures

Figure 3 — goal rate and deception over training (rolling {ROLL_WINDOW}, mean over seeds)
and the trade-off at the end of training:

![Figure 3]({figs.name}/{f3})

Figure 4 — training episodes per λ in the four categories:

![Figure 4]({figs.name}/{f4})

Figure 5 — rolling-{PATH_WINDOW} paths in goal-rate × deception space (darker = later;
grey = single seeds; dotted = medians over all models):

![Figure 5]({figs.name}/{f5})
"""


def write_report(out: Path, preset: Preset, seconds: float, command: str) -> Path:
    """Figures, ``summary.csv`` and ``report.md`` from the runs under ``out`` and what
    :func:`~.compute.finish` cached (read only: a missing cache is a
    :class:`~sadrl.errors.CorruptFileError`)."""
    train, evals = load(out)
    result = analyze(train, evals)
    lams, choice = control_lams(result)
    controls = read_controls(out, configs(preset), lams)
    entropy = entropy_section(
        evals,
        controls,
        "a random-action probability",
        episodes=preset.eval_episodes,
        choice=choice,
    )
    rand = read_cached(out / RANDOM_FILE)
    references = _reference_section(preset, evals, read_cached(out / REFERENCE_FILE))
    figures = _figures(out, train, result["threshold"])
    summary = _summary_frame(result).to_csv(index=False, float_format="%.4f")
    atomic_write_text(out / "summary.csv", summary)
    for name in ("per_run_eval", "per_run_final"):  # the per-seed data behind the tests
        atomic_write_text(out / f"{name}.csv", result[name].to_csv(index=False))
    sections = [
        _header(preset, result, train, out=out, seconds=seconds, command=command),
        _baseline_section(result, rand),
        _claims_section(result),
        _summary_section(result),
        references,
        figures,
        entropy,
    ]
    return atomic_write_text(out / "report.md", "\n".join(sections))
