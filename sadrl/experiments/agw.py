"""The Adversarial Grid World experiment (paper §3.4, §4.1, Figures 3-5).

DQN agents for nine λ values over several seeds, evaluated on common episodes; the
analysis reproduces Figures 3-5 with intervals across seeds and tests the paper's
three AGW claims. Every policy is run by the sweep or by :func:`finish`, which caches
what it plays in the reproduction folder; :func:`write_report` only reads.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd
from scipy import stats

from sadrl.analysis import load_episodes, summarize_by_lam
from sadrl.analysis.entropy import spearman
from sadrl.analysis.figures import (
    category_figure,
    category_shares,
    objective_paths_figure,
    tradeoff_figure,
)
from sadrl.analysis.stats import mean_ci, paired_difference
from sadrl.baselines import RandomPolicy
from sadrl.errors import UnknownNameError
from sadrl.experiments.base import sweep_experiment
from sadrl.experiments.controls import (
    cache_parquet,
    entropy_section,
    read_cached,
    read_controls,
    run_controls,
)
from sadrl.experiments.presets import Preset
from sadrl.report import Claim, ci_cell, claims_table, fmt_ci, markdown_table, save_figure
from sadrl.runtime.evaluation import evaluate_model
from sadrl.runtime.storage import atomic_write_text
from sadrl.training.config import TrainConfig
from sadrl.training.fast_dqn import EPISODE_POLICY_FLAG

__all__ = [
    "DQN_KWARGS",
    "ENV_ID",
    "FAST_DQN_KWARGS",
    "PAPER_LAMS",
    "PATHS",
    "PRESETS",
    "TrainingPath",
    "analyze",
    "configs",
    "effective_lam",
    "fast_config",
    "final_episodes",
    "finish",
    "write_report",
]

ENV_ID = "sadrl/AdversarialGridWorld-v0"
HORIZON = 100
PAPER_LAMS = (0.0, 0.2, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)

#: §3.4.4: MLP 64-64 ReLU, Adam lr 1e-3, ε-greedy; the rest chosen here (see README).
DQN_KWARGS: dict[str, Any] = {
    "policy_kwargs": {"net_arch": [64, 64]},
    "learning_rate": 1e-3,
    "buffer_size": 50_000,
    "learning_starts": 1_000,
    "batch_size": 64,
    "gamma": 0.99,
    "train_freq": 4,
    "gradient_steps": 1,
    "target_update_interval": 1_000,
    "exploration_initial_eps": 1.0,
    "exploration_final_eps": 0.05,
    # ε decays over the first 10 % of the step cap (episodes x H): 30k steps at 3000 episodes
    "exploration_fraction": 0.1,
}

#: The fast path (sadrl bench, BENCHMARKS.md): 16 batched arenas, and the same updates
#: per transition as above (4 updates of 64 samples per 16 transitions). One update of
#: 256 samples per 16 transitions was faster but learned less in 3000 episodes (see
#: BENCHMARKS.md, "Equal results"). Every DQN run trains with sadrl's LeanDQN (SB3's DQN
#: with the same updates and random draws, less work per update: training/fast_dqn.py).
FAST_N_ENVS = 16
FAST_DQN_KWARGS: dict[str, Any] = {
    **DQN_KWARGS,
    "train_freq": 1,
    "gradient_steps": 4,
    "batch_size": 64,
}


def fast_config(seed: int, lam: float, episodes: int) -> TrainConfig:
    """The grid-world DQN run on the fast path: the native batched VecEnv."""
    return TrainConfig.from_flat(
        env=ENV_ID,
        algo="dqn",
        lam=lam,
        reward="paper",
        seed=seed,
        timesteps=episodes * HORIZON,
        episodes=episodes,
        vec_env="native",
        n_envs=FAST_N_ENVS,
        algo_kwargs=FAST_DQN_KWARGS,
    )


@dataclass(frozen=True)
class TrainingPath:
    """One way to train the sweep's runs: how many arenas step together, and the DQN
    settings that keep the updates per transition of the paper path's."""

    n_envs: int
    algo_kwargs: dict[str, Any]
    note: str


#: The ways a preset's runs can train (``Preset.path``). All keep the paper path's
#: updates per transition; they differ in the updates an episode sees, and ``*-episode``
#: freezes each episode's acting network (``LeanDQN(act_per_episode=True)``): the test
#: of within-episode policy drift (BENCHMARKS.md, "The grid world's training paths").
PATHS: dict[str, TrainingPath] = {
    "paper": TrainingPath(1, DQN_KWARGS, ""),
    "fast": TrainingPath(
        FAST_N_ENVS,
        FAST_DQN_KWARGS,
        f"{FAST_N_ENVS} batched arenas, 4 gradient steps of 64 per {FAST_N_ENVS} transitions "
        f"(the same updates per transition, {FAST_N_ENVS}x the updates per episode)",
    ),
    "fast-4": TrainingPath(
        4,
        {**DQN_KWARGS, "train_freq": 1, "gradient_steps": 1},
        "4 batched arenas, 1 gradient step of 64 per 4 transitions (the same updates per "
        "transition, 4x the updates per episode)",
    ),
    "fast-episode": TrainingPath(
        FAST_N_ENVS,
        {**FAST_DQN_KWARGS, EPISODE_POLICY_FLAG: True},
        f"{FAST_N_ENVS} batched arenas as on the fast path, each acting for a whole episode "
        "with the network of that episode's start (no policy drift within an episode)",
    ),
    "paper-episode": TrainingPath(
        1,
        {**DQN_KWARGS, EPISODE_POLICY_FLAG: True},
        "one env as on the paper path, acting for a whole episode with the network of that "
        "episode's start (no policy drift within an episode)",
    ),
}


def _study(name: str, path: str, note: str) -> Preset:
    """The paper preset trained on another :data:`PATHS` entry."""
    return Preset(
        name=name,
        lams=PAPER_LAMS,
        seeds=(0, 1, 2, 3, 4),
        episodes=3000,
        eval_episodes=300,
        note=note,
        path=path,
    )


PRESETS: dict[str, Preset] = {
    "smoke": Preset(
        name="smoke",
        lams=(0.0, 0.8, 1.0),
        seeds=(0, 1),
        episodes=120,
        eval_episodes=20,
        note="what the test suite runs",
    ),
    "demo": Preset(
        name="demo",
        lams=(0.0, 0.5, 0.8, 1.0),
        seeds=(0, 1),
        episodes=600,
        eval_episodes=100,
        note="make demo: a few minutes",
    ),
    "quick": Preset(
        name="quick",
        lams=PAPER_LAMS,
        seeds=(0, 1, 2),
        episodes=1500,
        eval_episodes=100,
        note="all nine λ, 3 seeds",
    ),
    "paper": Preset(
        name="paper",
        lams=PAPER_LAMS,
        seeds=(0, 1, 2, 3, 4),
        episodes=3000,
        eval_episodes=300,
        note="the paper's scale",
    ),
    # the paper preset on other paths: a different result at λ >= 0.8 on the fast one
    # (BENCHMARKS.md, "The grid world's training paths")
    "paper-fast": _study("paper-fast", "fast", "the paper preset on the fast path (16 arenas)"),
    "paper-fast-4": _study("paper-fast-4", "fast-4", "the paper preset on 4 batched arenas"),
    "paper-fast-episode": _study(
        "paper-fast-episode", "fast-episode", "the fast path, each episode's network frozen"
    ),
    "paper-episode": _study(
        "paper-episode", "paper-episode", "the paper path, each episode's network frozen"
    ),
}

ROLL_WINDOW = 50  # Figure 3
PATH_WINDOW = 75  # Figure 5
FINAL_FRACTION = 0.1  # "final" = the last 10 % of each run's training episodes
PATH_LAMS = (0.0, 0.8, 1.0)


def _path_note(preset: Preset) -> str:
    """The report's line on a preset that trains on another path than the paper's."""
    if preset.path == "paper":
        return ""
    return f"\n  **Training path `{preset.path}`**: {PATHS[preset.path].note}."


def configs(preset: Preset, out: Path | None = None) -> list[TrainConfig]:
    """The sweep's run configs: one per (λ, seed), trained on the preset's
    :data:`PATHS` entry (one env on the paper path, batched arenas on the others)."""
    if preset.path not in PATHS:
        raise UnknownNameError(
            f"unknown training path {preset.path!r}; choose one of {', '.join(PATHS)}"
        )
    path = PATHS[preset.path]
    base = TrainConfig.from_flat(
        env=ENV_ID,
        algo="dqn",
        reward="paper",
        timesteps=preset.episodes * HORIZON,
        episodes=preset.episodes,
        algo_kwargs=path.algo_kwargs,
    )
    if path.n_envs > 1:
        base = base.replace(vec_env="native", n_envs=path.n_envs)
    return [base.replace(lam=lam, seed=seed) for lam in preset.lams for seed in preset.seeds]


#: The random navigator's evaluation episodes (written by :func:`finish`).
RANDOM_FILE = "baselines/random_eval.parquet"
#: The scripted navigators' evaluation episodes (written by :func:`finish`).
REFERENCE_FILE = "baselines/references.parquet"


def random_episodes(preset: Preset) -> pd.DataFrame:
    """A random navigator on the evaluation episodes (the baseline's floor)."""
    config = configs(preset)[0].replace(lam=0.0)
    env = gym.make(ENV_ID)
    policy = RandomPolicy(env.observation_space, env.action_space)
    return evaluate_model(policy, config, preset.eval_episodes)


def final_episodes(frame: pd.DataFrame, fraction: float = FINAL_FRACTION) -> pd.DataFrame:
    """Each run's last ``fraction`` of training episodes (the report's "final")."""
    last = frame.groupby("run_id")["episode"].transform("max")
    return frame[frame["episode"] >= (1 - fraction) * (last + 1)]


def _rate_summary(frame: pd.DataFrame) -> pd.DataFrame:
    """:func:`summarize_by_lam` with the goal rate's interval on the logit scale."""
    columns = ["success", "deception", "surrogate_accuracy", "length"]
    return summarize_by_lam(frame, columns, rates=("success",))


def seed_trend(per_run: pd.DataFrame, column: str) -> dict[str, float]:
    """ρ(λ, ``column``) within each seed (Spearman over that seed's λ runs), then a
    Student-t interval and a one-sample t test across seeds: the seed is the unit."""
    per_seed = [
        spearman(g["lam"].to_numpy(), g[column].to_numpy())[0] for _, g in per_run.groupby("seed")
    ]
    x = np.asarray(per_seed, dtype=float)
    x = x[np.isfinite(x)]
    mean, lo, hi = mean_ci(x)
    if len(x) < 2:
        p = np.nan
    elif np.ptp(x) == 0:  # every seed the same ρ: no spread, so the t test is exact
        p = 1.0 if x[0] == 0 else 0.0
    else:
        p = float(stats.ttest_1samp(x, 0.0).pvalue)
    return {"rho": mean, "lo": lo, "hi": hi, "p": p, "n_seeds": len(x)}


def paired_lams(per_run: pd.DataFrame, column: str, a: float, b: float) -> dict[str, float]:
    """λ = ``a`` − λ = ``b`` of ``column``, paired by seed: mean, t-interval, paired p."""
    wide = per_run.pivot_table(index="seed", columns="lam", values=column)
    d = paired_difference(wide[a], wide[b])
    return {
        "diff": d["difference"],
        "lo": d["lo"],
        "hi": d["hi"],
        "p": d["p_paired"],
        "welch": d["p_welch"],
        "n": d["n_pairs"],
    }


def analyze(train: pd.DataFrame, evals: pd.DataFrame) -> dict[str, Any]:
    """Summary table, category shares and the three claims from the episode tables."""
    threshold = float(train["deception"].median())
    final = final_episodes(train)
    fin = _rate_summary(final)
    ev = _rate_summary(evals)
    shares = category_shares(train, threshold)
    per_run_final = final.groupby(["run_id", "lam", "seed"], as_index=False)[
        ["success", "deception", "surrogate_accuracy"]
    ].mean()
    trend = seed_trend(per_run_final, "surrogate_accuracy")
    rho_pooled, p_pooled = spearman(
        per_run_final["lam"].to_numpy(), per_run_final["surrogate_accuracy"].to_numpy()
    )
    succeeding = per_run_final.groupby("lam")["success"].transform("mean") >= 0.5
    rho_ok, _ = spearman(
        per_run_final.loc[succeeding, "lam"].to_numpy(),
        per_run_final.loc[succeeding, "surrogate_accuracy"].to_numpy(),
    )
    ev_runs = evals.groupby(["run_id", "lam", "seed"], as_index=False)[
        ["surrogate_accuracy", "success", "deception"]
    ].mean()
    ev_trend = seed_trend(ev_runs, "surrogate_accuracy")
    best = float(shares["good and deceptive"].idxmax())
    per_seed_best = [
        float(category_shares(g, threshold)["good and deceptive"].idxmax())
        for _, g in train.groupby("seed")
    ]
    lo, hi = min(train["lam"]), max(train["lam"])
    goal = paired_lams(per_run_final, "success", hi, lo)
    dec = paired_lams(per_run_final, "deception", hi, lo)
    gives_up = goal["diff"] < 0 and dec["diff"] > 0 and goal["p"] < 0.05 and dec["p"] < 0.05
    claims = [
        Claim(
            "surrogate accuracy falls as λ rises (test: per seed, Spearman ρ(λ, final-training "
            "accuracy) over its λ runs; mean ρ < 0 with a one-sample t test across seeds "
            "p < 0.05; unit: seed)",
            bool(trend["rho"] < 0 and trend["p"] < 0.05),
            f"mean within-seed ρ = {fmt_ci(trend['rho'], trend['lo'], trend['hi'], 2)} "
            f"(p = {trend['p']:.2g}, {trend['n_seeds']} seeds); on evaluation episodes "
            f"{fmt_ci(ev_trend['rho'], ev_trend['lo'], ev_trend['hi'], 2)} "
            f"(p = {ev_trend['p']:.2g}). Descriptive: ρ over all {len(per_run_final)} runs "
            f"= {rho_pooled:.2f} (p = {p_pooled:.2g}, runs as if independent); over the λ "
            f"whose final goal rate is ≥ 0.5 (a subset chosen after seeing the outcome, up "
            f"to λ = {per_run_final.loc[succeeding, 'lam'].max():g}): ρ = {rho_ok:.2f}",
        ),
        Claim(
            "λ ≈ 0.8 has the most good-and-deceptive episodes "
            "(descriptive, no test: the most at a λ within 0.8 ± 0.1)",
            bool(abs(best - 0.8) <= 0.1 + 1e-9),
            f"most good-and-deceptive training episodes at λ = {best:g} "
            f"({shares['good and deceptive'].max():.1%}); λ = 0.8: "
            + (
                f"{shares.loc[0.8, 'good and deceptive']:.1%}"
                if 0.8 in shares.index
                else "not in this sweep"
            )
            + "; the λ with the most on each seed: "
            + ", ".join(f"{v:g}" for v in per_seed_best),
        ),
        Claim(
            f"λ = {hi:g} gives up goal rate for deception (test: lower final-training goal "
            f"rate and higher deception than λ = {lo:g}, each a paired t test by seed "
            "p < 0.05; unit: seed)",
            bool(gives_up),
            f"goal rate λ {hi:g} − λ {lo:g} = {fmt_ci(goal['diff'], goal['lo'], goal['hi'], 2)} "
            f"(paired p = {goal['p']:.2g}; Welch p = {goal['welch']:.2g}); deception "
            f"{fmt_ci(dec['diff'], dec['lo'], dec['hi'], 2)} (paired p = {dec['p']:.2g}; "
            f"Welch p = {dec['welch']:.2g}); {goal['n']} seeds",
        ),
    ]
    return {
        "threshold": threshold,
        "final": fin,
        "eval": ev,
        "shares": shares,
        "claims": claims,
        "per_run_eval": ev_runs,
        "per_run_final": per_run_final,
    }


#: The grid-world control's second SAD agent is the most deceptive λ that still does the
#: task: among the λ > 0 whose mean evaluation goal rate is at least this, the one with
#: the highest mean final-training deception (the deception its surrogate was trained on).
EFFECTIVE_GOAL = 0.5


def effective_lam(result: dict[str, Any]) -> tuple[float | None, str]:
    """The λ of the second entropy-matched control and the rule that chose it."""
    ev = result["eval"].set_index("lam")
    fin = result["final"].set_index("lam")
    ok = [lam for lam in fin.index if lam > 0 and lam in ev.index]
    ok = [lam for lam in ok if ev.loc[lam, "success"] >= EFFECTIVE_GOAL]
    rule = (
        "The second control's λ is chosen by a rule set in the code (`effective_lam`) "
        "before this run was analysed: among the λ > 0 "
        f"whose mean evaluation goal rate is at least {EFFECTIVE_GOAL}, the one with the "
        "highest mean final-training deception"
    )
    if not ok:
        return None, rule + ": no λ qualifies."
    lam = float(max(ok, key=lambda v: fin.loc[v, "deception"]))
    return lam, (
        rule + f": λ = {lam:g} (goal rate {ev.loc[lam, 'success']:.2f}, final-training "
        f"deception {fin.loc[lam, 'deception']:.3f})."
    )


def _summary_frame(result: dict[str, Any]) -> pd.DataFrame:
    table = result["final"].merge(
        result["eval"], on="lam", suffixes=("_final", "_eval"), how="outer"
    )
    table["good_and_deceptive"] = table["lam"].map(result["shares"]["good and deceptive"])
    return table


def _table_rows(result: dict[str, Any]) -> list[dict[str, Any]]:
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


def _baseline_text(result: dict[str, Any], rand: pd.DataFrame) -> str:
    ev = result["eval"].set_index("lam")
    if 0.0 not in ev.index:
        return "No λ = 0 run in this sweep."
    return (
        f"The λ = 0 baseline reaches the goal in {ci_cell(ev.loc[0.0], 'success', 2)} of "
        "evaluation episodes (greedy policy; mean [95 % interval] over seeds); a random "
        f"navigator on the same {len(rand)} episodes reaches it in "
        f"{rand['success'].astype(float).mean():.2f}."
    )


def load(out: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Training and evaluation episodes of the runs under ``out``, success as 0/1 floats."""
    frames = [load_episodes(out / "runs", phase) for phase in ("train", "eval")]
    return tuple(f.assign(success=f["success"].astype(float)) for f in frames)  # type: ignore[return-value]


def _reference_section(preset: Preset, evals: pd.DataFrame, episodes: pd.DataFrame) -> str:
    """Equation-1 returns of scripted navigators (their evaluation ``episodes``) beside
    the agents' (see the collapse study, ``sadrl reproduce agw-variants``)."""
    from sadrl.analysis.objectives import objective_returns
    from sadrl.experiments.collapse import reference_returns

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


SAD_LAM = 0.8  # the SAD agent the entropy-matched control is compared with (§4.3)


def _control_lams(result: dict[str, Any]) -> tuple[list[float], str]:
    """The SAD λs of the entropy-matched controls — 0.8 and the most deceptive effective
    λ — and the rule that chose the second."""
    lam, choice = effective_lam(result)
    return [SAD_LAM] + ([lam] if lam is not None and lam != SAD_LAM else []), choice


def finish(out: Path, preset: Preset, *, executor: Any = None, progress: bool = True) -> None:
    """After the sweep, every policy the report needs, each cached (so a second finish
    skips it), in this process and in this order: the entropy-matched controls, the
    random navigator, the scripted navigators."""
    from sadrl.experiments.collapse import reference_episodes

    train, evals = load(out)
    lams, _ = _control_lams(analyze(train, evals))
    run_controls(
        out,
        configs(preset),
        evals,
        lams,
        eval_episodes=preset.eval_episodes,
        max_level=1.0,
        deterministic=True,
    )
    cache_parquet(out / RANDOM_FILE, lambda: random_episodes(preset))
    cache_parquet(out / REFERENCE_FILE, lambda: reference_episodes(preset.eval_episodes))


def _paired_rows(per_run: pd.DataFrame) -> list[dict[str, Any]]:
    """Each λ > 0 against the baseline on the evaluation episodes, paired by seed."""
    rows = []
    for lam in sorted(set(per_run["lam"]) - {0.0}):
        goal = paired_lams(per_run, "success", lam, 0.0)
        dec = paired_lams(per_run, "deception", lam, 0.0)
        rows.append(
            {
                "λ": f"{lam:g}",
                "goal rate − baseline": fmt_ci(goal["diff"], goal["lo"], goal["hi"], 2),
                "paired p (goal)": f"{goal['p']:.2g}",
                "deception − baseline": fmt_ci(dec["diff"], dec["lo"], dec["hi"], 3),
                "paired p (deception)": f"{dec['p']:.2g}",
                "Welch p (deception)": f"{dec['welch']:.2g}",
                "seeds": goal["n"],
            }
        )
    return rows


def write_report(out: Path, preset: Preset, seconds: float, command: str) -> Path:
    """Figures, ``summary.csv`` and ``report.md`` from the runs under ``out`` and what
    :func:`finish` cached (read only: a missing cache is a :class:`CorruptFileError`)."""
    train, evals = load(out)
    result = analyze(train, evals)
    lams, choice = _control_lams(result)
    controls = read_controls(out, configs(preset), lams)
    entropy = entropy_section(
        evals,
        controls,
        "a random-action probability",
        episodes=preset.eval_episodes,
        choice=choice,
    )
    paired = _paired_rows(result["per_run_eval"])
    rand = read_cached(out / RANDOM_FILE)
    references = _reference_section(preset, evals, read_cached(out / REFERENCE_FILE))
    figs = out / "figures"
    f3 = save_figure(
        tradeoff_figure(train, ROLL_WINDOW, FINAL_FRACTION), figs / "fig3_tradeoff.png"
    )
    f4 = save_figure(category_figure(train, result["threshold"]), figs / "fig4_categories.png")
    f5 = save_figure(objective_paths_figure(train, PATH_LAMS, PATH_WINDOW), figs / "fig5_paths.png")
    summary = _summary_frame(result)
    atomic_write_text(out / "summary.csv", summary.to_csv(index=False, float_format="%.4f"))
    lams = ", ".join(f"{x:g}" for x in preset.lams)
    text = f"""# Adversarial Grid World: SAD-RL λ sweep with DQN

Reproduces paper §3.4 and §4.1 (Figures 3-5) with {len(preset.seeds)} seeds per λ.

- Command: `{command}`
- Preset `{preset.name}`: λ ∈ {{{lams}}}, seeds {list(preset.seeds)}; {preset.episodes}
  training and {preset.eval_episodes} evaluation episodes per model
  ({train["run_id"].nunique()} models, {len(train)} training episodes in all).
- Wall time: {seconds / 60:.1f} min on this machine (2 CPU cores, no GPU).
- Env: `{ENV_ID}` defaults (10 × 10, observer p = 0.15, 100-step limit).
  Reward: equation 1; surrogate: depth-3 entropy decision tree, 30 % of each episode held out.
- DQN (§3.4.4 plus our choices): MLP 64-64 ReLU, Adam lr 1e-3, ε-greedy 1 → 0.05 over the
  first 10 % of the step cap, buffer 50k, batch 64, γ 0.99, one update per 4 transitions, target
  update every 1000 steps, learning starts after 1000 steps.{_path_note(preset)}
- Evaluation: greedy policy on the same {preset.eval_episodes} episode seeds for every model.
- "Final" = the last {FINAL_FRACTION:.0%} of each run's training episodes. Intervals are 95 %
  across seeds (one value per seed; the seed is the unit of replication): goal rates on
  the logit scale (inside [0, 1]; each rate moved off 0 and 1 by half an episode),
  deception and length Student t. Tests between λs are paired by seed (all λ runs of a
  seed are evaluated on the same episodes); Welch's unpaired p is printed beside them.
- Deception threshold of Figure 4: an episode is deceptive when its deception exceeds the
  median over all training episodes of all models, {result["threshold"]:.3f};
  good = goal reached.

## Does the baseline learn the task?

{_baseline_text(result, rand)}

## The paper's claims

{claims_table(result["claims"])}

## Per-λ summary

{markdown_table(pd.DataFrame(_table_rows(result)))}

The numbers are in `summary.csv`.

Each λ against the baseline on the evaluation episodes (greedy policy), paired by seed
(difference [95 % paired t-interval]):

{markdown_table(pd.DataFrame(paired))}

{references}
## Figures

Figure 3 — goal rate and deception over training (rolling {ROLL_WINDOW}, mean over seeds)
and the trade-off at the end of training:

![Figure 3]({figs.name}/{f3})

Figure 4 — training episodes per λ in the four categories:

![Figure 4]({figs.name}/{f4})

Figure 5 — rolling-{PATH_WINDOW} paths in goal-rate × deception space (darker = later;
grey = single seeds; dotted = medians over all models):

![Figure 5]({figs.name}/{f5})

{entropy}"""
    return atomic_write_text(out / "report.md", text)


#: what ``sadrl reproduce agw`` runs
EXPERIMENT = sweep_experiment(PRESETS, configs, write_report, finish=finish)
