"""The Sharks and Minnows report: Figures 6-7, the CSV tables and ``report.md``, from
the runs and what :func:`.compute.finish` cached (read only). Each section is built by
one small function; :func:`write_report` combines them."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from sadrl.analysis import load_episodes
from sadrl.experiments.controls import entropy_section, read_cached
from sadrl.experiments.sam.analyze import analyze, load_noise, noise_tables, read_sam_controls
from sadrl.experiments.sam.compute import (
    SCRIPTED_FILE,
    TRAJECTORY_FILE,
    fig6_agents,
    trajectory_arrays,
)
from sadrl.experiments.sam.figures import plot_trajectory, win_deception_figure
from sadrl.experiments.sam.presets import ENV_ID, N_ENVS, SamPreset
from sadrl.report import (
    ci_cell,
    claims_table,
    fmt_ci,
    machine_line,
    markdown_table,
    p_phrase,
    save_figure,
    tests_line,
)
from sadrl.runtime.evaluation import EVAL_SEED
from sadrl.runtime.storage import atomic_write_csv, atomic_write_text, read_json

__all__ = ["write_report"]


def _header(out: Path, preset: SamPreset, seconds: float, command: str) -> str:
    """The title and the run's settings: preset, machine, env, PPO, evaluation, intervals."""
    return f"""# Sharks and Minnows: curriculum PPO and SAD-RL λ agents

Reproduces paper §3.5 and §4.2 (Figures 6-7) with {len(preset.seeds)} seeds per λ.

- Command: `{command}`
- Preset `{preset.name}`: λ ∈ {{{", ".join(f"{x:g}" for x in preset.lams)}}}, seeds
  {list(preset.seeds)}; per seed a curriculum base (each stage ends at 80 % wins over its last
  {preset.stage_window} episodes or after {preset.stage_max_episodes} episodes), then
  {preset.episodes} training episodes per λ with {preset.checkpoints} checkpoints, each evaluated on
  the same {preset.eval_episodes} episodes against the equal-speed pure-pursuit shark.
{machine_line(out, seconds)}
- Env: `{ENV_ID}` defaults. Reward: equation 1 (H = 6000) plus the env's dense reward;
  surrogate: depth-7 regression tree, ε = 0.5, 30 % of each episode held out.
- PPO (§3.5.6 plus our choices): actor and critic 64-64 tanh, clip 0.2, Adam lr 3e-4,
  {N_ENVS} batched arenas × 128 steps per rollout, batch 512, 5 epochs, γ 0.995, GAE 0.95,
  rewards scaled by a running return std (VecNormalize; equation 1 reaches ±H).
- Evaluation: the stochastic policy (sampled actions), as it was trained.
- Intervals: 95 % across seeds (final checkpoint, one value per seed; the seed is the unit
  of replication): win, survive and death rates and deception (1 − Ā, in [0, 1]) on the
  logit scale (inside [0, 1]; each value moved off 0 and 1 by half an episode); differences
  inside [−1, 1] on the same scale. Tests against the baseline are paired by seed (the λ
  runs of a seed continue one curriculum base and share evaluation episodes); Welch's
  unpaired p is printed beside them. A test with fewer than 3 seeds, or no spread across
  them, gives no p: the report says "too few seeds" or "no variance" in its place, and a
  claim resting on it is "not tested"."""


def _curriculum_section(out: Path, preset: SamPreset) -> str:
    """Each seed's curriculum stages: episodes and final win rate, ``(cap)`` where the
    stage ended at its episode cap rather than at the criterion."""
    lines = []
    for seed in preset.seeds:
        path = out / "base" / f"seed{seed}" / "curriculum.json"
        if path.is_file():
            log = read_json(path)["stages"]
            stages = ", ".join(
                f"{s['stage']} {s['episodes']} ep → {s['final_success_rate']:.0%}"
                + ("" if s["reached_criterion"] else " (cap)")
                for s in log
            )
            lines.append(f"- seed {seed}: {stages}")
    return "## Curriculum\n\n" + "\n".join(lines)


def _baseline_section(table: pd.DataFrame, scripted: pd.DataFrame, episodes: int) -> str:
    """The baseline's final win rate beside the straight-line and random minnows'."""
    wins = scripted.groupby("policy")["task_outcome"].apply(lambda s: float((s > 0).mean()))
    base_row = table[table["lam"] == 0.0]
    base_text = (
        f"The λ = 0 baseline (final checkpoint) wins {ci_cell(base_row.iloc[0], 'win', 2)} "
        "of evaluation "
        if len(base_row)
        else "No λ = 0 run; "
    ) + (
        f"episodes; on the same {episodes} episodes a straight-line minnow wins "
        f"{wins.get('straight line', float('nan')):.2f} and a random one "
        f"{wins.get('random', float('nan')):.2f}."
    )
    return f"## Does the baseline learn the task?\n\n{base_text}"


def _outcomes_section(table: pd.DataFrame) -> str:
    """Per λ at the final checkpoint: win, survive, death and deception with intervals."""
    rows = [
        {
            "λ": f"{r['lam']:g}",
            "seeds": int(r["n_seeds"]),
            "win": ci_cell(r, "win", 2),
            "survive": ci_cell(r, "survive", 2),
            "death": ci_cell(r, "death", 2),
            "deception": ci_cell(r, "deception", 2),
        }
        for _, r in table.iterrows()
    ]
    return f"""## Per-λ outcomes (final checkpoint)

{markdown_table(pd.DataFrame(rows))}

Per-checkpoint numbers are in `checkpoints.csv`, the table above in `summary.csv`, the
paired differences to the baseline in `paired.csv`."""


def _compare_table(compare: pd.DataFrame) -> str:
    """Per λ: win and deception sampled and deterministic, and their paired difference."""
    rows = [
        {
            "λ": f"{r['lam']:g}",
            "win (sampled)": fmt_ci(*r["win_sampled"], 2),
            "win (deterministic)": fmt_ci(*r["win_deterministic"], 2),
            "deception (sampled)": fmt_ci(*r["deception_sampled"], 3),
            "deception (deterministic)": fmt_ci(*r["deception_deterministic"], 3),
            "deterministic − sampled": fmt_ci(*r["deception_det_minus_sampled"], 3),
            "paired p": r["untested"] or f"{r['p_paired']:.2g}",
        }
        for _, r in compare.iterrows()
    ]
    return markdown_table(pd.DataFrame(rows))


def _vs_baseline_table(vs: pd.DataFrame) -> str:
    """Each SAD agent's deception against the baseline under each way of evaluating.

    p values are printed ``.2g`` (``nan`` where undefined), not with
    :func:`sadrl.report.fmt_p` (``—``): the report's text stays as it was; a paired p
    the test could not give reads as its reason (``too few seeds``, ``no variance``)."""
    rows = [
        {
            "λ": f"{r.lam:g}",
            "evaluation": r.way,
            "SAD − baseline deception": fmt_ci(r.difference, r.lo, r.hi, 3),
            "paired p": r.untested or f"{r.p_paired:.2g}",
            "Welch p": f"{r.p_welch:.2g}",
            "seeds": int(r.n_pairs),
        }
        for r in vs.itertuples()
    ]
    return markdown_table(pd.DataFrame(rows))


def _std_table(std: pd.DataFrame) -> str:
    """Checkpoints down, one column per λ and action dimension (speed, turn)."""
    dims = [c for c in std.columns if c.startswith("std_")]
    wide = std.pivot(index="checkpoint", columns="lam", values=dims)
    wide.columns = [f"λ={lam:g} {'speed' if d == 'std_0' else 'turn'}" for d, lam in wide.columns]
    return markdown_table(wide.map(lambda v: f"{v:.3f}").reset_index())


def _noise_section(tables: dict[str, pd.DataFrame]) -> str:
    """Sampled against deterministic evaluation, and the policy std per checkpoint."""
    vs = tables["vs_baseline"]
    survives = ", ".join(
        f"λ = {r.lam:g}: {r.difference:+.3f} ({p_phrase('paired p', r.p_paired, r.untested)})"
        for r in vs[vs["way"] == "deterministic"].itertuples()
    )
    return f"""## Structure or noise? Sampled and deterministic evaluation

PPO's policy is a Gaussian around a mean action; an opponent predicting a sampled action
also fails on the noise. Every checkpoint was evaluated twice on the same episodes: with
sampled actions (as trained; the tables above) and with the mean action (deterministic,
no noise). Final checkpoint, mean [95 % interval] across seeds (win and deception:
logit-scale intervals of per-seed values); `deterministic − sampled` is paired by seed.

{_compare_table(tables["compare"])}

Deception of each SAD agent against the baseline, paired by seed, under each way of
evaluating (what survives when the noise is removed: {survives}):

{_vs_baseline_table(vs)}

Policy std (exp of PPO's state-independent log-std) of each action dimension (speed,
turn), mean over seeds, per λ and checkpoint:

{_std_table(tables["std"])}
"""


def _draw_figures(
    out: Path, preset: SamPreset, result: dict[str, Any], paths: pd.DataFrame
) -> list[str]:
    """Figure 6 (one PNG per agent, from the cached episodes ``paths``) and Figure 7;
    the file names, Figure 7 last."""
    figs = out / "figures"
    names = []
    for lam, label in fig6_agents(preset):
        minnow, shark, outcome = trajectory_arrays(paths, label)
        fig = plot_trajectory(
            minnow, shark, outcome=outcome, title=f"λ = {lam:g} minnow (seed {preset.seeds[0]})"
        )
        names.append(save_figure(fig, figs / f"fig6_{label}.png"))
    fig7 = win_deception_figure(result["points"], result["medians"])
    return [*names, save_figure(fig7, figs / "fig7_win_deception.png")]


def _figures_section(names: list[str]) -> str:
    """Links to Figure 6's episodes and Figure 7 (``names`` from :func:`_draw_figures`)."""
    *fig6, fig7 = names
    links = "\n\n".join(f"![Figure 6](figures/{n})" for n in fig6)
    return f"""## Figures

Figure 6 — one evaluation episode (seed {EVAL_SEED}) of the baseline and the λ = 0.5 minnow
with the shark's path:

{links}

Figure 7 — win proportion vs deception (1 − Ā) for every checkpoint, with 1-3σ ellipses
per λ; dotted lines are the medians over all checkpoints:

![Figure 7](figures/{fig7})"""


def _write_tables(out: Path, result: dict[str, Any], noise: dict[str, pd.DataFrame]) -> None:
    """``policy_std.csv``, ``paired.csv``, ``summary.csv``, ``checkpoints.csv`` and the
    mode-action evaluation's ``checkpoints_deterministic.csv`` (one row per run and
    checkpoint: the per-seed data behind the deterministic findings)."""
    atomic_write_csv(out / "policy_std.csv", noise["std"])
    atomic_write_csv(out / "paired.csv", result["paired"])
    atomic_write_text(out / "summary.csv", result["table"].to_csv(index=False, float_format="%.4f"))
    atomic_write_text(
        out / "checkpoints.csv", result["points"].to_csv(index=False, float_format="%.4f")
    )
    atomic_write_csv(out / "checkpoints_deterministic.csv", noise["deterministic_points"])


def _entropy(out: Path, preset: SamPreset, evals: pd.DataFrame) -> str:
    """The entropy-matched and policy-std-matched controls' section (§4.3)."""
    controls, std_control = read_sam_controls(out, preset)
    return entropy_section(
        evals,
        controls,
        "Gaussian action noise (σ)",
        episodes=preset.eval_episodes,
        std_control=std_control,
    )


def write_report(out: Path, preset: SamPreset, seconds: float, command: str) -> Path:
    """Figures 6-7, ``summary.csv`` and ``report.md`` from the runs under ``out`` and what
    :func:`.compute.finish` cached (read only: a missing cache is a
    :class:`~sadrl.errors.CorruptFileError`)."""
    evals = load_episodes(out / "runs", "eval")
    result = analyze(evals, preset.eval_episodes)
    entropy = _entropy(out, preset, evals)
    noise = noise_tables(evals, *load_noise(out, preset), preset.eval_episodes)
    scripted = read_cached(out / SCRIPTED_FILE)
    paths = read_cached(out / TRAJECTORY_FILE)
    _write_tables(out, result, noise)
    names = _draw_figures(out, preset, result, paths)
    sections = [
        _header(out, preset, seconds, command),
        _curriculum_section(out, preset),
        _baseline_section(result["table"], scripted, preset.eval_episodes),
        "## The paper's claims\n\n"
        + claims_table(result["claims"])
        + "\n\n"
        + tests_line(
            result["paired"]["p_paired"],
            result["paired"]["p_holm"],
            "one family (every λ's deception and win tests; `paired.csv`'s `p_holm`)",
            stated="the paper's claims; their verdicts use the raw paired p",
        ),
        _outcomes_section(result["table"]),
        _noise_section(noise),
        _figures_section(names),
        entropy,
    ]
    return atomic_write_text(out / "report.md", "\n\n".join(sections))
