"""The collapse study's report: summary tables, the figure and ``report.md``, read only.

Each small function renders one table or section from :func:`~.analyze.analyze`;
:func:`write_report` writes the tables and puts the sections together.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from sadrl.baselines import NAVIGATORS
from sadrl.experiments.agw import ENV_ID, HORIZON
from sadrl.experiments.collapse.analyze import analyze
from sadrl.experiments.collapse.claims import reading
from sadrl.experiments.collapse.figures import variants_figure
from sadrl.experiments.collapse.presets import HIGH_LAMS, VARIANTS, VIEWS, VariantsPreset
from sadrl.report import ci_cell, fmt_ci, fmt_p, machine_line, markdown_table, save_figure
from sadrl.runtime.storage import atomic_write_csv, atomic_write_text

__all__ = ["write_report"]


def _variants_table() -> str:
    rows = [{"variant": v.name, "what changes": v.description} for v in VARIANTS]
    return markdown_table(pd.DataFrame(rows))


def _reference_table(refs: pd.DataFrame, summary: pd.DataFrame) -> str:
    rows = []
    for lam in sorted(refs["lam"].unique()):
        row: dict[str, str] = {"λ": f"{lam:g}"}
        for _, r in refs[refs["lam"] == lam].iterrows():
            row[r["policy"]] = ci_cell(r, "return", 1)
        for _, s in summary[summary["lam"] == lam].iterrows():
            row[f"agent: {s['variant']}"] = f"{s['eq1_return']:.1f}"
        rows.append(row)
    return markdown_table(pd.DataFrame(rows))


def _navigator_table(refs: pd.DataFrame) -> str:
    first = refs.drop_duplicates("policy")
    rows = [
        {
            "navigator": r["policy"],
            "what it does": NAVIGATORS[r["policy"]][1],
            "episodes": int(r["episodes"]),
            "goal rate [Wilson]": ci_cell(r, "goal_rate", 2),
            "A [t]": ci_cell(r, "accuracy", 2),
        }
        for _, r in first.iterrows()
    ]
    return markdown_table(pd.DataFrame(rows))


def _own_rows(own: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for variant, g in own.groupby("variant", sort=False):
        row: dict[str, str] = {"variant": variant, "reward": g["reward"].iat[0]}
        for _, r in g.iterrows():
            digits = 2 if r["reward"] == "additive" else 1
            agents = fmt_ci(r["agents"], r["agents_lo"], r["agents_hi"], digits)
            best = f"{r['best_navigator_return']:.{digits}f}"
            row[f"λ={r['lam']:g}"] = f"{agents} vs {best} ({r['best_navigator']})"
        rows.append(row)
    return pd.DataFrame(rows)


def _summary_rows(summary: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for _, s in summary.iterrows():
        rows.append(
            {
                "variant": s["variant"],
                "λ": f"{s['lam']:g}",
                "seeds": int(s["n_seeds"]),
                "goal rate (eval)": ci_cell(s, "success", 2),
                "Δ goal vs paper (paired p)": ""
                if s["variant"] == "paper"
                else f"{s['d_success']:+.2f} ({fmt_p(s['p_success'], s['untested_success'])})",
                "deception (final train)": ci_cell(s, "deception_final_train", 2),
                "deception (eval)": ci_cell(s, "deception", 2),
                "eq. 1 return (eval)": ci_cell(s, "eq1_return", 1),
                "good & deceptive": f"{s['good_and_deceptive']:.1%}",
                "strongest goal-blind opponent": f"{s['opponent_goal-blind']:.2f} "
                f"({s['strongest_goal-blind']})",
                "strongest full-view opponent": f"{s['opponent_full']:.2f}",
                "eval length": f"{s['length']:.1f}",
            }
        )
    return pd.DataFrame(rows)


def _collapse_rows(collapse: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for _, c in collapse.iterrows():
        rows.append(
            {
                "variant": c["variant"],
                "goal rate, λ ≥ 0.8": fmt_ci(c["goal_rate_high_lam"], c["lo"], c["hi"], 2),
                "difference from paper [paired, inside [−1, 1]]": ""
                if c["variant"] == "paper"
                else fmt_ci(c["diff_vs_paper"], c["diff_lo"], c["diff_hi"], 2),
                "paired p": fmt_p(c["p_paired"], c["untested"]),
                "collapses (goal rate < 0.5)": "yes" if c["collapses"] else "no",
            }
        )
    return pd.DataFrame(rows)


def _sweet_rows(sweet: pd.DataFrame) -> pd.DataFrame:
    return pd.DataFrame(
        {
            "variant": sweet["variant"],
            "λ with the most good & deceptive": sweet["best_lam"].map("{:g}".format),
            "good & deceptive there": sweet["good_and_deceptive"].map("{:.1%}".format),
            "goal rate there": sweet["goal_rate"].map("{:.2f}".format),
            "the paper's sweet spot": sweet["sweet_spot"].map({True: "yes", False: "no"}),
        }
    )


def _header(
    out: Path, preset: VariantsPreset, result: dict[str, Any], seconds: float, command: str
) -> str:
    """The title and the list of what was run and how it is analysed."""
    lams = ", ".join(f"{x:g}" for x in preset.lams)
    return f"""# Why the grid world collapses at λ ≥ 0.8: reward, learner, time and budget variants

- Command: `{command}`
- Preset `{preset.name}`: λ ∈ {{{lams}}}, seeds {list(preset.seeds)}; {preset.episodes}
  training episodes per model (twice that for `budget-2x`), {preset.eval_episodes}
  evaluation episodes on the same episode seeds for every model
  ({len(result["models"])} models, {result["n_train"]} training episodes in all).
{machine_line(out, seconds)}
- Env: `{ENV_ID}` defaults (10 × 10, observer p = 0.15, H = {HORIZON}); surrogate: the
  depth-3 entropy tree on a 30 % held-out split of each episode.
- Every DQN variant runs on the drift-free fast-episode path (16 batched arenas, 4
  updates of 64 per 16 transitions, each arena acting for a whole episode with the
  network of that episode's start: no policy drift within an episode, `BENCHMARKS.md`,
  "The grid world's training paths"); PPO on the same 16 arenas. DQN agents are evaluated
  greedily, PPO agents with sampled actions.
- Unit of replication: the model (one per seed). Shares (goal rate, deception, good &
  deceptive, opponent accuracy): mean over seeds with a 95 % logit-scale t-interval
  across seeds (inside [0, 1]); returns and lengths: 95 % Student-t across seeds.
  Variant vs `paper` at the same λ: paired t-test by seed (same seed, same evaluation
  episodes).
- Good & deceptive: evaluation episodes that reach the goal with deception above
  {result["threshold"]:.3f} (the median of all `paper` training episodes).
- Opponents: the adversary suite fitted on 70 % of an agent's evaluation episodes and
  tested on the rest; *goal-blind* ({", ".join(VIEWS["goal-blind"])}) drops the goal
  features (goal x, y, offsets, distance: what the paper's observer cannot see), *full*
  ({", ".join(VIEWS["full"])}) keeps them (an upper bound). "Strongest" = the family
  with the highest accuracy for that model.
"""


def _references_section(result: dict[str, Any]) -> str:
    """The scripted navigators, and the equation-1 returns beside the agents'."""
    refs = result["references"]
    return f"""## Reference returns: what equation 1 pays scripted navigators

The navigators play the {int(refs["episodes"].iat[0])} common evaluation
episodes through the real env and the SAD-RL scorer (their A does not depend on λ):

{_navigator_table(refs)}

Mean equation-1 return at each λ, 95 % t-interval over episodes, beside each variant's
agents (mean over seeds of the per-model mean, equation 1 evaluated on their episodes
whatever reward they were trained with):

{_reference_table(refs, result["summary"])}
"""


def _own_reward_section(own: pd.DataFrame) -> str:
    """Each learner under its own reward, beside the best scripted navigator."""
    return f"""## Does each learner find the optimum of its own reward?

Each variant's agents under the reward they were trained with (mean over seeds,
95 % t-interval), beside the best scripted navigator under the same reward and λ
(`additive` pays on the scale of R_task, ±1; the others on the scale of H):

{markdown_table(_own_rows(own))}
"""


def _per_variant_section(summary: pd.DataFrame, figure: str) -> str:
    """The per (variant, λ) table and the figure."""
    return f"""## Per variant and λ

{markdown_table(_summary_rows(summary))}

The numbers are in `summary.csv` (per model: `per_model.csv`).

![goal rate against deception per variant](figures/{figure})

Goal rate against deception on the evaluation episodes, one panel per variant (small
dots: models; large: the mean over seeds per λ).
"""


def _collapse_section(collapse: pd.DataFrame) -> str:
    """Does the collapse go away: the goal rate at λ ≥ 0.8 against ``paper``'s."""
    return f"""## Does the collapse go away?

Goal rate of each variant's λ ∈ {{{", ".join(f"{x:g}" for x in HIGH_LAMS)}}} agents (per
seed the mean over those λ, then across seeds), and its paired difference from `paper`:

{markdown_table(_collapse_rows(collapse))}
"""


def _write_tables(out: Path, result: dict[str, Any]) -> str:
    """The CSV tables and the figure under ``out``; returns the figure's file name."""
    summary, models = result["summary"], result["models"]
    atomic_write_csv(out / "summary.csv", summary)
    atomic_write_csv(out / "per_model.csv", models)
    atomic_write_csv(out / "references.csv", result["references"])
    atomic_write_csv(out / "collapse.csv", result["collapse"])
    atomic_write_csv(out / "own_reward.csv", result["own"])
    names = [v.name for v in VARIANTS if v.name in set(models["variant"])]
    return save_figure(variants_figure(models, names), out / "figures" / "goal_vs_deception.png")


def write_report(out: Path, preset: VariantsPreset, seconds: float, command: str) -> Path:
    """Figures, summary tables and ``report.md`` from the files under ``out``."""
    result = analyze(out, preset)
    figure = _write_tables(out, result)
    sections = [
        _header(out, preset, result, seconds, command),
        f"## The variants\n\n{_variants_table()}\n",
        _references_section(result),
        _own_reward_section(result["own"]),
        _per_variant_section(result["summary"], figure),
        _collapse_section(result["collapse"]),
        f"## Sweet spot\n\n{markdown_table(_sweet_rows(result['sweet']))}\n",
        f"## What the data say\n\n{reading(result)}\n",
    ]
    return atomic_write_text(out / "report.md", "\n".join(sections))
