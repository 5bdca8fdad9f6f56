"""The Adversarial Grid World experiment (paper §3.4, §4.1, Figures 3-5).

DQN agents for nine λ values over several seeds, evaluated on common episodes; the
analysis reproduces Figures 3-5 with intervals across seeds and tests the paper's
three AGW claims.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import pandas as pd
from scipy import stats

from sadrl.analysis import load_episodes, summarize_by_lam
from sadrl.analysis.figures import (
    category_figure,
    category_shares,
    objective_paths_figure,
    tradeoff_figure,
)
from sadrl.analysis.stats import mean_ci, welch_p
from sadrl.baselines import RandomPolicy
from sadrl.evaluation import evaluate_model
from sadrl.experiments.entropy_control import control_section
from sadrl.experiments.presets import Preset
from sadrl.io import atomic_write_parquet, atomic_write_text
from sadrl.report import Claim, ci_cell, claims_table, fmt_ci, markdown_table, save_figure
from sadrl.training.config import TrainConfig

__all__ = [
    "DQN_KWARGS",
    "ENV_ID",
    "FAST_DQN_KWARGS",
    "PAPER_LAMS",
    "PRESETS",
    "analyze",
    "configs",
    "fast_config",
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
#: BENCHMARKS.md, "Equal results").
FAST_N_ENVS = 16
FAST_DQN_KWARGS: dict[str, Any] = {
    **DQN_KWARGS,
    "train_freq": 1,
    "gradient_steps": 4,
    "batch_size": 64,
}


def fast_config(seed: int, lam: float, episodes: int) -> TrainConfig:
    """The grid-world DQN run on the fast path: the native batched VecEnv."""
    return TrainConfig(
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


PRESETS: dict[str, Preset] = {
    "smoke": Preset("smoke", (0.0, 0.8, 1.0), (0, 1), 120, 20, "what the test suite runs"),
    "demo": Preset("demo", (0.0, 0.5, 0.8, 1.0), (0, 1), 600, 100, "make demo: a few minutes"),
    "quick": Preset("quick", PAPER_LAMS, (0, 1, 2), 1500, 100, "all nine λ, 3 seeds"),
    "paper": Preset("paper", PAPER_LAMS, (0, 1, 2, 3, 4), 3000, 300, "the paper's scale"),
}

ROLL_WINDOW = 50  # Figure 3
PATH_WINDOW = 75  # Figure 5
FINAL_FRACTION = 0.1  # "final" = the last 10 % of each run's training episodes
PATH_LAMS = (0.0, 0.8, 1.0)


def configs(preset: Preset, out: Path | None = None) -> list[TrainConfig]:
    """The sweep's run configs: one per (λ, seed)."""
    base = TrainConfig(
        env=ENV_ID,
        algo="dqn",
        reward="paper",
        timesteps=preset.episodes * HORIZON,
        episodes=preset.episodes,
        algo_kwargs=DQN_KWARGS,
    )
    return [base.replace(lam=lam, seed=seed) for lam in preset.lams for seed in preset.seeds]


def random_baseline(out: Path, preset: Preset) -> pd.DataFrame:
    """A random navigator on the evaluation episodes (cached in ``baselines/``)."""
    path = out / "baselines" / "random_eval.parquet"
    if path.is_file():
        return pd.read_parquet(path)
    config = configs(preset)[0].replace(lam=0.0)
    env = gym.make(ENV_ID)
    policy = RandomPolicy(env.observation_space, env.action_space)
    frame = evaluate_model(policy, config, preset.eval_episodes)
    atomic_write_parquet(path, frame)
    return frame


def _final(frame: pd.DataFrame) -> pd.DataFrame:
    last = frame.groupby("run_id")["episode"].transform("max")
    return frame[frame["episode"] >= (1 - FINAL_FRACTION) * (last + 1)]


def analyze(train: pd.DataFrame, evals: pd.DataFrame) -> dict[str, Any]:
    """Summary table, category shares and the three claims from the episode tables."""
    threshold = float(train["deception"].median())
    final = _final(train)
    fin = summarize_by_lam(final, ["success", "deception", "surrogate_accuracy"])
    ev = summarize_by_lam(evals, ["success", "deception", "length"])
    shares = category_shares(train, threshold)
    per_run_final = final.groupby(["run_id", "lam"], as_index=False)[
        ["success", "deception", "surrogate_accuracy"]
    ].mean()
    rho, p_rho = stats.spearmanr(per_run_final["lam"], per_run_final["surrogate_accuracy"])
    succeeding = per_run_final.groupby("lam")["success"].transform("mean") >= 0.5
    rho_ok, p_ok = stats.spearmanr(
        per_run_final.loc[succeeding, "lam"], per_run_final.loc[succeeding, "surrogate_accuracy"]
    )
    ev_runs = evals.groupby(["run_id", "lam"], as_index=False)["surrogate_accuracy"].mean()
    rho_ev, p_ev = stats.spearmanr(ev_runs["lam"], ev_runs["surrogate_accuracy"])
    best = float(shares["good and deceptive"].idxmax())
    lo, hi = min(train["lam"]), max(train["lam"])
    at_lo = per_run_final[per_run_final["lam"] == lo]
    at_hi = per_run_final[per_run_final["lam"] == hi]
    p_goal = welch_p(at_lo["success"], at_hi["success"])
    p_dec = welch_p(at_hi["deception"], at_lo["deception"])
    gives_up = (
        at_hi["success"].mean() < at_lo["success"].mean()
        and at_hi["deception"].mean() > at_lo["deception"].mean()
        and p_goal < 0.05
        and p_dec < 0.05
    )
    claims = [
        Claim(
            "surrogate accuracy falls as λ rises (test: Spearman ρ(λ, accuracy) < 0, p < 0.05)",
            bool(rho < 0 and p_rho < 0.05),
            f"Spearman ρ(λ, final-training accuracy) = {rho:.2f} (p = {p_rho:.2g}, "
            f"{len(per_run_final)} runs); on evaluation episodes ρ = {rho_ev:.2f} "
            f"(p = {p_ev:.2g}); "
            f"over the λ whose final goal rate is ≥ 0.5 only (up to "
            f"{per_run_final.loc[succeeding, 'lam'].max():g}): ρ = {rho_ok:.2f} (p = {p_ok:.2g})",
        ),
        Claim(
            "λ ≈ 0.8 has the most good-and-deceptive episodes "
            "(test: the most at a λ within 0.8 ± 0.1)",
            bool(abs(best - 0.8) <= 0.1 + 1e-9),
            f"most good-and-deceptive training episodes at λ = {best:g} "
            f"({shares['good and deceptive'].max():.1%}); λ = 0.8: "
            + (
                f"{shares.loc[0.8, 'good and deceptive']:.1%}"
                if 0.8 in shares.index
                else "not in this sweep"
            ),
        ),
        Claim(
            f"λ = {hi:g} gives up goal rate for deception (test: lower goal rate and higher "
            f"deception than λ = {lo:g}, each Welch p < 0.05)",
            bool(gives_up),
            f"final goal rate {at_hi['success'].mean():.2f} vs {at_lo['success'].mean():.2f} "
            f"at λ = {lo:g} (Welch p = {p_goal:.2g}); deception "
            f"{at_hi['deception'].mean():.2f} vs {at_lo['deception'].mean():.2f} (p = {p_dec:.2g})",
        ),
    ]
    return {"threshold": threshold, "final": fin, "eval": ev, "shares": shares, "claims": claims}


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


def _reference_section(out: Path, preset: Preset, evals: pd.DataFrame) -> str:
    """Equation-1 returns of scripted navigators beside the agents' (see the collapse
    study, ``sadrl reproduce agw-variants``); the navigators' episodes are cached."""
    from sadrl.analysis.objectives import objective_returns
    from sadrl.experiments.agw_variants import reference_episodes, reference_returns

    path = out / "baselines" / "references.parquet"
    if path.is_file():
        episodes = pd.read_parquet(path)
    else:
        episodes = reference_episodes(preset.eval_episodes)
        atomic_write_parquet(path, episodes)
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


def write_report(out: Path, preset: Preset, seconds: float, command: str) -> Path:
    """Figures, ``summary.csv`` and ``report.md`` from the runs under ``out``."""
    train, evals = load(out)
    result = analyze(train, evals)
    entropy = control_section(
        out,
        configs(preset),
        evals,
        evals,
        sad_lam=SAD_LAM,
        eval_episodes=preset.eval_episodes,
        max_level=1.0,
        deterministic=True,
        noise="a random-action probability",
    )
    rand = random_baseline(out, preset)
    references = _reference_section(out, preset, evals)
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
  first 10 % of the step cap, buffer 50k, batch 64, γ 0.99, train every 4 steps, target
  update every 1000 steps, learning starts after 1000 steps.
- Evaluation: greedy policy on the same {preset.eval_episodes} episode seeds for every model.
- "Final" = the last {FINAL_FRACTION:.0%} of each run's training episodes. Intervals are 95 %
  Student-t intervals across seeds (one value per seed), not clipped to [0, 1].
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
