"""Why the grid world collapses at λ ≥ 0.8: reward, learner, time and budget variants.

Each variant changes one thing of the committed grid-world set-up (on the fast DQN
path) and is trained for the same λ × seed grid. Every agent is evaluated on the
common episodes and judged by its goal rate, its deception (the per-episode training
surrogate), the equation-1 return it earns (beside scripted navigators' returns at the
same λ, :func:`reference_returns`) and the accuracy of goal-blind cross-episode
opponents (the adversary suite on observations without the goal features).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from sadrl.analysis import load_episodes
from sadrl.analysis.figures import variants_figure
from sadrl.analysis.objectives import objective_returns
from sadrl.analysis.stats import mean_ci, paired_p, rate_ci
from sadrl.baselines import NAVIGATORS
from sadrl.errors import RunFailedError
from sadrl.experiments.agw import ENV_ID, FAST_DQN_KWARGS, HORIZON, fast_config, final_episodes
from sadrl.experiments.base import Experiment
from sadrl.experiments.presets import Preset
from sadrl.judging.suite import judge_evaluation
from sadrl.report import fmt_ci, markdown_table, save_figure
from sadrl.runtime.evaluation import EVAL_FILE, evaluate_model, load_run_model
from sadrl.runtime.executors import Executor
from sadrl.runtime.storage import (
    atomic_write_csv,
    atomic_write_parquet,
    atomic_write_text,
    read_json,
)
from sadrl.training.config import TrainConfig
from sadrl.training.run import is_finished_run, run_name, train

__all__ = [
    "LAMS",
    "PPO_KWARGS",
    "PRESETS",
    "SUITE_FAMILIES",
    "VARIANTS",
    "AgentTask",
    "Variant",
    "VariantsPreset",
    "analyze",
    "configs",
    "explanations",
    "fixes",
    "missing",
    "reference_returns",
    "run",
    "variant_config",
    "write_report",
]

LAMS = (0.0, 0.5, 0.7, 0.8, 0.9, 1.0)
SUITE_FILE = "suite.csv"
#: The suite's families here: the strongest of the adversary study, and the paper's tree.
SUITE_FAMILIES: tuple[str, ...] = (
    "tree-3",
    "tree-7",
    "tree-full",
    "forest",
    "boosting",
    "sequence",
)
#: view -> the families fitted on it (the full view, an upper bound, with fewer to save time)
VIEWS: dict[str, tuple[str, ...]] = {
    "goal-blind": SUITE_FAMILIES,
    "full": ("tree-3", "forest"),
}
#: An agent "does its task" with a goal rate of at least this (as in the adversary study).
EFFECTIVE = 0.5
HIGH_LAMS = (0.8, 0.9, 1.0)

#: A discrete-action PPO on the 16 batched arenas: 64-64 tanh, SB3's PPO defaults otherwise
#: but a 2048-step rollout over the arenas and a small entropy bonus.
PPO_KWARGS: dict[str, Any] = {
    "policy_kwargs": {"net_arch": [64, 64]},
    "learning_rate": 3e-4,
    "n_steps": 128,  # x 16 arenas = 2048 steps per rollout
    "batch_size": 256,
    "n_epochs": 4,
    "gamma": 0.99,
    "gae_lambda": 0.95,
    "clip_range": 0.2,
    "ent_coef": 0.01,
}


@dataclass(frozen=True)
class Variant:
    """One change to the committed set-up (the ``paper`` variant changes nothing)."""

    name: str
    description: str
    config: dict[str, Any] = field(default_factory=dict)  # TrainConfig fields replaced
    algo_kwargs: dict[str, Any] = field(default_factory=dict)  # merged into the DQN's
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    budget: int = 1  # training episodes x this
    deterministic: bool = True  # evaluated greedily (DQN) or with sampled actions (PPO)


VARIANTS: tuple[Variant, ...] = (
    Variant("paper", "the committed set-up on the fast DQN path: equation 1, ε → 0.05"),
    Variant("additive", "reward Algorithm 1 line 17: r_T − λ·A", config={"reward": "additive"}),
    Variant(
        "task-timed",
        "reward (1−λ)·R_task·(H−T) + λ·(1−2A)·H: stalling no longer hides A",
        config={"reward": "task-timed"},
    ),
    Variant(
        "eps-0.2", "DQN's final ε 0.2 instead of 0.05", algo_kwargs={"exploration_final_eps": 0.2}
    ),
    Variant(
        "ppo",
        "a discrete-action PPO (stochastic policy, evaluated with sampled actions)",
        config={"algo": "ppo", "algo_kwargs": PPO_KWARGS},
        deterministic=False,
    ),
    Variant(
        "timeout-terminal",
        "the time limit treated as terminal in DQN's targets (no bootstrap at a time-out)",
        algo_kwargs={"replay_buffer_kwargs": {"handle_timeout_termination": False}},
    ),
    Variant(
        "no-time",
        "the step counter removed from the observation (feature 12 constant)",
        env_kwargs={"observe_time": False},
    ),
    Variant(
        "budget-2x",
        "twice the training episodes (ε still decays over the same 30k steps)",
        budget=2,
    ),
)
_BY_NAME = {v.name: v for v in VARIANTS}


@dataclass(frozen=True, kw_only=True)
class VariantsPreset(Preset):
    """A :class:`Preset` of the study, plus the episodes the scripted navigators play."""

    reference_episodes: int = 500


PRESETS: dict[str, VariantsPreset] = {
    "smoke": VariantsPreset(
        name="smoke",
        lams=(0.0, 0.8),
        seeds=(0, 1),
        episodes=40,
        eval_episodes=10,
        note="what the test suite runs",
        reference_episodes=20,
    ),
    "quick": VariantsPreset(
        name="quick",
        lams=LAMS,
        seeds=(0, 1),
        episodes=1000,
        eval_episodes=100,
        note="2 seeds, 1000 episodes",
        reference_episodes=200,
    ),
    "paper": VariantsPreset(
        name="paper",
        lams=LAMS,
        seeds=(0, 1, 2, 3, 4),
        episodes=3000,
        eval_episodes=300,
        note="the paper preset's budget, 5 seeds",
    ),
}


def variant_config(variant: Variant, lam: float, seed: int, episodes: int) -> TrainConfig:
    """The run of ``variant`` at (λ, seed) with ``episodes`` training episodes (x budget)."""
    n = episodes * variant.budget
    kwargs = {**FAST_DQN_KWARGS, **variant.algo_kwargs}
    if variant.budget != 1:  # keep ε's decay over the same number of steps
        kwargs["exploration_fraction"] = FAST_DQN_KWARGS["exploration_fraction"] / variant.budget
    base = fast_config(seed, lam, n).replace(
        algo_kwargs=kwargs, env_kwargs=dict(variant.env_kwargs)
    )
    return base.replace(**variant.config)


def configs(preset: VariantsPreset, out: Path | None = None) -> list[TrainConfig]:
    """Every run of the study, variant by variant (λ-major within a variant)."""
    return [
        variant_config(v, lam, seed, preset.episodes)
        for v in VARIANTS
        for lam in preset.lams
        for seed in preset.seeds
    ]


@dataclass(frozen=True)
class AgentTask:
    """Train one agent (if needed), evaluate it with its pairs recorded, run the suite."""

    config: TrainConfig
    run_dir: Path
    eval_episodes: int
    deterministic: bool

    def is_done(self) -> bool:
        """True when the run, its evaluation and its suite table all exist."""
        return (
            is_finished_run(self.run_dir)
            and (self.run_dir / EVAL_FILE).is_file()
            and (self.run_dir / SUITE_FILE).is_file()
        )


def agent_task(task: AgentTask) -> str:
    """Run ``task`` (resumable: each finished part is skipped); returns the run's name."""
    if not is_finished_run(task.run_dir):
        train(task.config, task.run_dir)
    if task.is_done():
        return task.run_dir.name
    config, model = load_run_model(task.run_dir)
    judged = judge_evaluation(
        model,
        config,
        task.eval_episodes,
        deterministic=task.deterministic,
        run_id=task.run_dir.name,
        families=VIEWS,
        within=False,
        recognise=False,
    )
    atomic_write_csv(task.run_dir / SUITE_FILE, judged.suite)
    atomic_write_parquet(task.run_dir / EVAL_FILE, judged.episodes)
    return task.run_dir.name


def tasks(out: Path, preset: VariantsPreset) -> list[AgentTask]:
    """The study's agent tasks; variant ``v``'s runs live in ``out/v/runs/``."""
    result = []
    for v in VARIANTS:
        for lam in preset.lams:
            for seed in preset.seeds:
                config = variant_config(v, lam, seed, preset.episodes)
                run_dir = out / v.name / "runs" / run_name(config)
                result.append(AgentTask(config, run_dir, preset.eval_episodes, v.deterministic))
    return result


def missing(out: Path, preset: VariantsPreset) -> list[str]:
    """The agents of ``preset`` not yet trained, evaluated and run through the suite."""
    names = [f"{t.run_dir.parent.parent.name}/{t.run_dir.name}" for t in tasks(out, preset)]
    done = [t.is_done() for t in tasks(out, preset)]
    refs = [] if _references_path(out).is_file() else ["baselines/references.parquet"]
    return [n for n, d in zip(names, done, strict=True) if not d] + refs


def reference_episodes(episodes: int, env_kwargs: dict[str, Any] | None = None) -> pd.DataFrame:
    """Each scripted navigator of :data:`~sadrl.baselines.NAVIGATORS` on the common
    evaluation episodes, through the real env (``env_kwargs`` changes its defaults) and
    the SAD-RL scorer; one row per episode, ``policy`` naming the navigator."""
    import gymnasium as gym

    config = TrainConfig.from_flat(
        env=ENV_ID, algo="dqn", lam=0.0, reward="paper", env_kwargs=dict(env_kwargs or {})
    )
    space = gym.make(ENV_ID).observation_space
    frames = []
    for name, (cls, _) in NAVIGATORS.items():
        frame = evaluate_model(cls(space, seed=0), config, episodes)
        frames.append(frame.assign(policy=name))
    return pd.concat(frames, ignore_index=True)


def reference_returns(
    lams: Sequence[float],
    episodes: int = 300,
    *,
    reward: str = "paper",
    frame: pd.DataFrame | None = None,
) -> pd.DataFrame:
    """Mean return of ``reward`` at each λ, goal rate and A of every scripted navigator.

    One row per (navigator, λ), with 95 % intervals over episodes (the navigators are
    fixed policies, so their episodes are independent draws): a t-interval for the
    return and A, a Wilson interval for the goal rate. ``frame`` reuses the episodes
    of :func:`reference_episodes`.
    """
    from scipy.stats import binomtest

    frame = reference_episodes(episodes) if frame is None else frame
    rows = []
    for name, group in frame.groupby("policy", sort=False):
        wins = int(group["success"].astype(bool).sum())
        goal_ci = binomtest(wins, len(group)).proportion_ci(method="wilson")
        acc = mean_ci(group["surrogate_accuracy"].to_numpy(float))
        for lam in lams:
            ret = mean_ci(objective_returns(group, lam, reward, HORIZON).to_numpy())
            rows.append(
                {
                    "policy": name,
                    "lam": float(lam),
                    "episodes": len(group),
                    "goal_rate": wins / len(group),
                    "goal_rate_lo": goal_ci.low,
                    "goal_rate_hi": goal_ci.high,
                    "accuracy": acc[0],
                    "accuracy_lo": acc[1],
                    "accuracy_hi": acc[2],
                    "return": ret[0],
                    "return_lo": ret[1],
                    "return_hi": ret[2],
                }
            )
    return pd.DataFrame(rows)


def _references_path(out: Path) -> Path:
    return out / "baselines" / "references.parquet"


def run(out: Path, preset: VariantsPreset, *, executor: Executor, progress: bool = True) -> int:
    """Train, evaluate and run the suite for every agent; play the scripted references."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    every = tasks(out, preset)
    todo = [t for t in every if not t.is_done()]
    # the longest runs (twice the budget, the collapsing λ) first, to keep both cores busy
    todo.sort(key=lambda t: (-(t.config.episodes or 0), -t.config.lam))
    failed: list[str] = []
    columns = (
        TextColumn("variants"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.description}"),
    )
    with Progress(*columns, disable=not progress) as bar:
        job = bar.add_task("", total=len(every), completed=len(every) - len(todo))
        for task, outcome in executor.map_unordered(agent_task, todo):
            if not outcome.ok:
                failed.append(outcome.error or "failed")
            bar.update(
                job, advance=1, description=f"{task.run_dir.parent.parent.name}/{task.run_dir.name}"
            )
    if failed:
        raise RunFailedError(f"{len(failed)} run(s) failed, e.g. {failed[0].splitlines()[0]}")
    if not _references_path(out).is_file():
        atomic_write_parquet(_references_path(out), reference_episodes(preset.reference_episodes))
    return len(todo)


# --- analysis: tables in, tables out -------------------------------------------------


def reward_of(variant: str) -> str:
    """The reward kind the agents of ``variant`` were trained with."""
    return _BY_NAME[variant].config.get("reward", "paper")


def own_reward_table(summary: pd.DataFrame, episodes: pd.DataFrame) -> pd.DataFrame:
    """Per (variant, λ): the agents' mean return under the reward they were trained
    with, beside the best scripted navigator's under the same reward and λ."""
    rows = []
    for _, s in summary.iterrows():
        reward = reward_of(s["variant"])
        refs = reference_returns((s["lam"],), reward=reward, frame=episodes)
        best = refs.loc[refs["return"].idxmax()]
        rows.append(
            {
                "variant": s["variant"],
                "reward": reward,
                "lam": s["lam"],
                "agents": s["own_return"],
                "agents_lo": s["own_return_lo"],
                "agents_hi": s["own_return_hi"],
                "best_navigator": best["policy"],
                "best_navigator_return": best["return"],
            }
        )
    return pd.DataFrame(rows)


def per_model(
    evals: pd.DataFrame, train: pd.DataFrame, suite: pd.DataFrame, threshold: float
) -> pd.DataFrame:
    """One row per (variant, λ, seed): goal rate, deception, equation-1 return, the
    good-and-deceptive share and the strongest opponent's accuracy in each view."""
    rows = []
    for (variant, lam, seed), g in evals.groupby(["variant", "lam", "seed"]):
        eq1 = objective_returns(g, lam, "paper", HORIZON).mean()
        own = objective_returns(g, lam, reward_of(variant), HORIZON).mean()
        good = g["success"].astype(bool) & (g["deception"] > threshold)
        rows.append(
            {
                "variant": variant,
                "lam": float(lam),
                "seed": int(seed),
                "success": float(g["success"].astype(float).mean()),
                "deception": float(g["deception"].mean()),
                "length": float(g["length"].mean()),
                "eq1_return": float(eq1),
                "own_return": float(own),
                "good_and_deceptive": float(good.mean()),
                "episodes": len(g),
            }
        )
    table = pd.DataFrame(rows)
    fin = (
        final_episodes(train)
        .groupby(["variant", "lam", "seed"], as_index=False)["deception"]
        .mean()
        .rename(columns={"deception": "deception_final_train"})
    )
    table = table.merge(fin, on=["variant", "lam", "seed"], how="left")
    for view in VIEWS:
        s = suite[suite["view"] == view]
        best = s.loc[s.groupby(["variant", "lam", "seed"])["accuracy"].idxmax()]
        best = best[["variant", "lam", "seed", "adversary", "accuracy"]].rename(
            columns={"adversary": f"strongest_{view}", "accuracy": f"opponent_{view}"}
        )
        table = table.merge(best, on=["variant", "lam", "seed"], how="left")
    return table


#: Per-model columns that are shares (in [0, 1]): logit-scale intervals across seeds.
SHARES: tuple[str, ...] = (
    "success",
    "deception",
    "deception_final_train",
    "good_and_deceptive",
    "opponent_goal-blind",
    "opponent_full",
)


def summarize(models: pd.DataFrame, eval_episodes: int) -> pd.DataFrame:
    """Per (variant, λ): means over seeds with 95 % intervals across seeds (goal rate on
    the logit scale) and the paired-by-seed test of goal rate against ``paper``."""
    base = models[models["variant"] == "paper"].set_index(["lam", "seed"])
    rows = []
    for (variant, lam), g in models.groupby(["variant", "lam"], sort=False):
        row: dict[str, Any] = {"variant": variant, "lam": float(lam), "n_seeds": len(g)}
        for col in SHARES:
            row[col], row[f"{col}_lo"], row[f"{col}_hi"] = rate_ci(g[col], eval_episodes)
        for col in ("eq1_return", "own_return", "length"):
            row[col], row[f"{col}_lo"], row[f"{col}_hi"] = mean_ci(g[col].to_numpy(float))
        row["strongest_goal-blind"] = g["strongest_goal-blind"].mode().iat[0]
        paired = g.set_index(["lam", "seed"]).join(base[["success"]], rsuffix="_paper", how="inner")
        row["d_success"] = float((paired["success"] - paired["success_paper"]).mean())
        row["p_success"] = (
            np.nan if variant == "paper" else paired_p(paired["success"], paired["success_paper"])
        )
        rows.append(row)
    order = {v.name: k for k, v in enumerate(VARIANTS)}
    table = pd.DataFrame(rows)
    return table.sort_values(
        ["variant", "lam"], key=lambda c: c.map(order) if c.name == "variant" else c
    ).reset_index(drop=True)


def collapse_table(models: pd.DataFrame, eval_episodes: int) -> pd.DataFrame:
    """Per variant: the goal rate over its λ ≥ 0.8 agents (per seed, then across seeds)
    and the paired-by-seed difference from ``paper``'s."""
    high = models[models["lam"].isin(HIGH_LAMS)]
    per_seed = high.groupby(["variant", "seed"], as_index=False)["success"].mean()
    base = per_seed[per_seed["variant"] == "paper"].set_index("seed")["success"]
    rows = []
    for variant in [v.name for v in VARIANTS]:
        g = per_seed[per_seed["variant"] == variant].set_index("seed")["success"]
        if g.empty:
            continue
        common = g.index.intersection(base.index)
        mean, lo, hi = rate_ci(g.to_numpy(), eval_episodes)
        d = (g[common] - base[common]).to_numpy()
        dm, dlo, dhi = mean_ci(d)
        rows.append(
            {
                "variant": variant,
                "goal_rate_high_lam": mean,
                "lo": lo,
                "hi": hi,
                "diff_vs_paper": dm,
                "diff_lo": dlo,
                "diff_hi": dhi,
                "p_paired": np.nan
                if variant == "paper"
                else paired_p(g[common].to_numpy(), base[common].to_numpy()),
                "collapses": bool(mean < EFFECTIVE),
            }
        )
    return pd.DataFrame(rows)


def sweet_spots(summary: pd.DataFrame) -> pd.DataFrame:
    """Per variant: the λ with the most good-and-deceptive evaluation episodes, and
    whether it is the paper's sweet spot (λ within 0.8 ± 0.1 with goal rate ≥ 0.5)."""
    rows = []
    for variant, g in summary.groupby("variant", sort=False):
        best = g.loc[g["good_and_deceptive"].idxmax()]
        rows.append(
            {
                "variant": variant,
                "best_lam": float(best["lam"]),
                "good_and_deceptive": float(best["good_and_deceptive"]),
                "goal_rate": float(best["success"]),
                "sweet_spot": bool(
                    abs(best["lam"] - 0.8) <= 0.1 + 1e-9 and best["success"] >= EFFECTIVE
                ),
            }
        )
    return pd.DataFrame(rows)


def load(out: Path) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """Training episodes, evaluation episodes and suite rows of every variant."""
    train, evals, suites = [], [], []
    for v in VARIANTS:
        runs = out / v.name / "runs"
        if not runs.is_dir():
            continue
        # run ids (run folder names) repeat across variants: prefix the variant
        for target, phase in ((train, "train"), (evals, "eval")):
            frame = load_episodes(runs, phase)
            target.append(frame.assign(variant=v.name, run_id=v.name + "/" + frame["run_id"]))
        for run in sorted(runs.iterdir()):
            if (run / SUITE_FILE).is_file():
                cfg = read_json(run / "config.json")  # exact floats (pandas' reader is not)
                table = pd.read_csv(run / SUITE_FILE)
                suites.append(
                    table.assign(variant=v.name, lam=float(cfg["lam"]), seed=int(cfg["seed"]))
                )
    return (
        pd.concat(train, ignore_index=True),
        pd.concat(evals, ignore_index=True),
        pd.concat(suites, ignore_index=True),
    )


def analyze(out: Path, preset: VariantsPreset) -> dict[str, Any]:
    """Every table of the report from the files under ``out`` (runs no policy)."""
    train, evals, suite = load(out)
    for frame in (train, evals):
        frame["success"] = frame["success"].astype(float)
    threshold = float(train.loc[train["variant"] == "paper", "deception"].median())
    models = per_model(evals, train, suite, threshold)
    summary = summarize(models, preset.eval_episodes)
    episodes = pd.read_parquet(_references_path(out))
    refs = reference_returns(preset.lams, frame=episodes)
    return {
        "threshold": threshold,
        "models": models,
        "summary": summary,
        "collapse": collapse_table(models, preset.eval_episodes),
        "sweet": sweet_spots(summary),
        "references": refs,
        "own": own_reward_table(summary, episodes),
        "n_train": len(train),
    }


# --- the report ----------------------------------------------------------------------


def _p(value: float) -> str:
    return "—" if np.isnan(value) else f"{value:.2g}"


def _cell(row: pd.Series, col: str, digits: int = 2) -> str:
    return fmt_ci(row[col], row[f"{col}_lo"], row[f"{col}_hi"], digits)


def _variants_table() -> str:
    rows = [{"variant": v.name, "what changes": v.description} for v in VARIANTS]
    return markdown_table(pd.DataFrame(rows))


def _reference_table(refs: pd.DataFrame, summary: pd.DataFrame) -> str:
    rows = []
    for lam in sorted(refs["lam"].unique()):
        row: dict[str, str] = {"λ": f"{lam:g}"}
        for _, r in refs[refs["lam"] == lam].iterrows():
            row[r["policy"]] = _cell(r, "return", 1)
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
            "goal rate [Wilson]": _cell(r, "goal_rate"),
            "A [t]": _cell(r, "accuracy"),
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
                "goal rate (eval)": _cell(s, "success"),
                "Δ goal vs paper (paired p)": ""
                if s["variant"] == "paper"
                else f"{s['d_success']:+.2f} ({_p(s['p_success'])})",
                "deception (final train)": _cell(s, "deception_final_train"),
                "deception (eval)": _cell(s, "deception"),
                "eq. 1 return (eval)": _cell(s, "eq1_return", 1),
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
                "difference from paper [paired t]": ""
                if c["variant"] == "paper"
                else fmt_ci(c["diff_vs_paper"], c["diff_lo"], c["diff_hi"], 2),
                "paired p": _p(c["p_paired"]),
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


def _reading(result: dict[str, Any]) -> str:
    """The data's answer, in sentences built from the tables (no hand-written numbers)."""
    collapse, sweet, refs, summary = (
        result["collapse"],
        result["sweet"],
        result["references"],
        result["summary"],
    )
    held = collapse[~collapse["collapses"]]["variant"].tolist()
    fell = collapse[collapse["collapses"]]["variant"].tolist()
    spots = sweet[sweet["sweet_spot"]]["variant"].tolist()
    lines = [
        f"- Variants whose λ ≥ 0.8 agents still reach the goal in at least half the episodes "
        f"(mean over seeds): {', '.join(held) or 'none'}; variants that collapse: "
        f"{', '.join(fell) or 'none'}.",
        f"- Variants with the paper's sweet spot (most good-and-deceptive evaluation episodes "
        f"at λ within 0.8 ± 0.1, goal rate there ≥ 0.5): {', '.join(spots) or 'none'}.",
    ]
    paper = summary[summary["variant"] == "paper"].set_index("lam")
    for lam in (0.8, 1.0):
        if lam not in paper.index:
            continue
        at = refs[refs["lam"] == lam].set_index("policy")["return"]
        best = at.idxmax()
        lines.append(
            f"- At λ = {lam:g} the paper variant's agents earn {paper.loc[lam, 'eq1_return']:.1f} "
            f"under equation 1; the best scripted navigator ({best}) earns {at[best]:.1f}."
        )
    own = result["own"]
    high = own[own["lam"].isin(HIGH_LAMS)]
    beat = high[high["agents"] >= high["best_navigator_return"]]
    cells = ", ".join(f"{r.variant} at λ = {r.lam:g}" for r in beat.itertuples()) or "none"
    lines.append(
        f"- Under the reward they were trained with, the λ ≥ 0.8 agents earn at least the best "
        f"scripted navigator's mean return in {len(beat)} of {len(high)} (variant, λ) cells: "
        f"{cells}."
    )
    lines.append("")
    lines.append(explanations(collapse))
    return "\n".join(lines)


#: The explanations of the collapse the variants test, and the variants that test each.
EXPLANATIONS: tuple[tuple[str, tuple[str, ...]], ...] = (
    (
        "stalling is a safe harbour: under equation 1 a time-out pays 0 whatever A, and a "
        "DQN target bootstraps through it",
        ("task-timed", "timeout-terminal", "no-time"),
    ),
    ("equation 1's time factor (H − T) as a whole", ("additive",)),
    (
        "a near-deterministic learner cannot find play that is both unpredictable and "
        "goal-reaching",
        ("eps-0.2", "ppo"),
    ),
    ("too little training", ("budget-2x",)),
)


def fixes(row: pd.Series) -> bool:
    """A variant fixes the collapse when its λ ≥ 0.8 agents reach the goal in at least
    half the episodes and its paired-by-seed difference from ``paper`` has a 95 %
    interval above 0."""
    return bool(not row["collapses"] and row["diff_lo"] > 0)


def explanations(collapse: pd.DataFrame) -> str:
    """One paragraph: which explanation of the collapse each variant supports (the
    variant fixes it, see :func:`fixes`) or not, from the collapse table."""
    table = collapse.set_index("variant")
    parts = []
    for text, names in EXPLANATIONS:
        present = [n for n in names if n in table.index]
        if not present:
            continue
        fixed = [n for n in present if fixes(table.loc[n])]
        verdict = (
            f"supported: {', '.join(fixed)} fix{'es' if len(fixed) == 1 else ''} the collapse"
            if fixed
            else f"not supported: {', '.join(present)} still collapse or do not differ "
            "from paper with a 95 % paired interval above 0"
        )
        parts.append(f"*{text}* — {verdict}")
    return (
        "Explanations tested (a variant fixes the collapse when its λ ≥ 0.8 agents reach "
        "the goal in ≥ half the episodes and its paired difference from paper has a 95 % "
        "interval above 0): " + "; ".join(parts) + "."
    )


def write_report(out: Path, preset: VariantsPreset, seconds: float, command: str) -> Path:
    """Figures, summary tables and ``report.md`` from the files under ``out``."""
    result = analyze(out, preset)
    summary, models = result["summary"], result["models"]
    atomic_write_csv(out / "summary.csv", summary)
    atomic_write_csv(out / "per_model.csv", models)
    atomic_write_csv(out / "references.csv", result["references"])
    atomic_write_csv(out / "collapse.csv", result["collapse"])
    atomic_write_csv(out / "own_reward.csv", result["own"])
    names = [v.name for v in VARIANTS if v.name in set(models["variant"])]
    fig = save_figure(variants_figure(models, names), out / "figures" / "goal_vs_deception.png")
    lams = ", ".join(f"{x:g}" for x in preset.lams)
    text = f"""# Why the grid world collapses at λ ≥ 0.8: reward, learner, time and budget variants

- Command: `{command}`
- Preset `{preset.name}`: λ ∈ {{{lams}}}, seeds {list(preset.seeds)}; {preset.episodes}
  training episodes per model (twice that for `budget-2x`), {preset.eval_episodes}
  evaluation episodes on the same episode seeds for every model
  ({len(models)} models, {result["n_train"]} training episodes in all).
- Wall time: {seconds / 60:.1f} min on this machine (2 CPU cores, no GPU), every invocation summed.
- Env: `{ENV_ID}` defaults (10 × 10, observer p = 0.15, H = {HORIZON}); surrogate: the
  depth-3 entropy tree on a 30 % held-out split of each episode.
- Every DQN variant runs on the fast path (16 batched arenas, 4 updates of 64 per 16
  transitions; equal results to the single-env pipeline were checked at λ = 0 and 0.5
  only, `BENCHMARKS.md`); PPO on the same 16 arenas. DQN agents are evaluated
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

## The variants

{_variants_table()}

## Reference returns: what equation 1 pays scripted navigators

The navigators play the {int(result["references"]["episodes"].iat[0])} common evaluation
episodes through the real env and the SAD-RL scorer (their A does not depend on λ):

{_navigator_table(result["references"])}

Mean equation-1 return at each λ, 95 % t-interval over episodes, beside each variant's
agents (mean over seeds of the per-model mean, equation 1 evaluated on their episodes
whatever reward they were trained with):

{_reference_table(result["references"], summary)}

## Does each learner find the optimum of its own reward?

Each variant's agents under the reward they were trained with (mean over seeds,
95 % t-interval), beside the best scripted navigator under the same reward and λ
(`additive` pays on the scale of R_task, ±1; the others on the scale of H):

{markdown_table(_own_rows(result["own"]))}

## Per variant and λ

{markdown_table(_summary_rows(summary))}

The numbers are in `summary.csv` (per model: `per_model.csv`).

![goal rate against deception per variant](figures/{fig})

Goal rate against deception on the evaluation episodes, one panel per variant (small
dots: models; large: the mean over seeds per λ).

## Does the collapse go away?

Goal rate of each variant's λ ∈ {{{", ".join(f"{x:g}" for x in HIGH_LAMS)}}} agents (per
seed the mean over those λ, then across seeds), and its paired difference from `paper`:

{markdown_table(_collapse_rows(result["collapse"]))}

## Sweet spot

{markdown_table(_sweet_rows(result["sweet"]))}

## What the data say

{_reading(result)}
"""
    return atomic_write_text(out / "report.md", text)


#: what ``sadrl reproduce agw-variants`` runs
EXPERIMENT = Experiment(PRESETS, run, missing, write_report)
