"""The Sharks and Minnows experiment (paper §3.5, §4.2, Figures 6-7).

Per seed, a PPO minnow learns through the shark curriculum (stationary → slow →
half-speed → equal-speed pure pursuit); that base policy is continued for each λ
with checkpoints, and every checkpoint is evaluated against the equal-speed shark.
Every policy is run by the sweep or by :func:`finish`, which caches what it plays in
the reproduction folder; :func:`write_report` only reads.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch

from sadrl.analysis import load_episodes, mean_ci
from sadrl.analysis.figures import plot_trajectory, win_deception_figure
from sadrl.analysis.stats import paired_difference, paired_p, rate_ci
from sadrl.baselines import ConstantPolicy, RandomPolicy
from sadrl.envs.sharks_minnows import SharksAndMinnowsEnv
from sadrl.errors import CorruptFileError, RunFailedError
from sadrl.experiments.base import sweep_experiment
from sadrl.experiments.controls import (
    SAD_STD_LAM,
    cache_parquet,
    control_runs,
    entropy_section,
    policy_std,
    read_cached,
    read_controls,
    read_std_control,
    require,
    run_controls,
    run_std_control,
)
from sadrl.experiments.presets import Preset
from sadrl.report import Claim, ci_cell, claims_table, fmt_ci, markdown_table, save_figure
from sadrl.runtime.evaluation import EVAL_SEED, evaluate_model, load_run_model
from sadrl.runtime.executors import Executor
from sadrl.runtime.storage import (
    atomic_write_csv,
    atomic_write_parquet,
    atomic_write_text,
    read_json,
)
from sadrl.training.config import TrainConfig
from sadrl.training.curriculum import Curriculum, train_curriculum
from sadrl.training.run import run_name

__all__ = [
    "PAPER_LAMS",
    "PPO_KWARGS",
    "PRESETS",
    "BaseTask",
    "NoiseTask",
    "analyze",
    "base_config",
    "configs",
    "finish",
    "noise_tables",
    "prepare",
    "write_report",
]

ENV_ID = "sadrl/SharksAndMinnows-v0"
PAPER_LAMS = (0.0, 0.25, 0.5, 0.75)
N_ENVS = 32
EVAL_CHECKPOINTS = True
#: PPO's policy is stochastic; it is evaluated as trained (sampled actions)
DETERMINISTIC_EVAL = False

#: §3.5.6: actor and critic 64-64 tanh, clip 0.2, Adam lr 3e-4; the rest chosen here.
PPO_KWARGS: dict[str, Any] = {
    "policy_kwargs": {"net_arch": [64, 64]},  # SB3's PPO default activation is tanh
    "learning_rate": 3e-4,
    "clip_range": 0.2,
    "n_steps": 128,  # x 32 arenas = 4096 steps per rollout
    "batch_size": 512,
    "n_epochs": 5,
    "gamma": 0.995,
    "gae_lambda": 0.95,
    "ent_coef": 0.0,
}

STAGES: tuple[tuple[str, dict[str, Any]], ...] = (
    ("stationary", {"shark_policy": "stationary"}),
    ("slow", {"shark_policy": "pursuit", "shark_speed_fraction": 0.25}),
    ("half", {"shark_policy": "pursuit", "shark_speed_fraction": 0.5}),
    ("equal", {"shark_policy": "pursuit", "shark_speed_fraction": 1.0}),
)


@dataclass(frozen=True, kw_only=True)
class SamPreset(Preset):
    """A SaM scale: adds the curriculum's per-stage cap and the checkpoint count."""

    stage_max_episodes: int = 3000
    stage_window: int = 200
    checkpoints: int = 7


PRESETS: dict[str, SamPreset] = {
    "smoke": SamPreset(
        name="smoke",
        lams=(0.0, 0.5),
        seeds=(0, 1),
        episodes=64,
        eval_episodes=16,
        note="tests",
        stage_max_episodes=64,
        stage_window=32,
        checkpoints=2,
    ),
    "demo": SamPreset(
        name="demo",
        lams=PAPER_LAMS,
        seeds=(0, 1),
        episodes=600,
        eval_episodes=100,
        note="a few minutes",
        stage_max_episodes=400,
        stage_window=100,
        checkpoints=3,
    ),
    "quick": SamPreset(
        name="quick",
        lams=PAPER_LAMS,
        seeds=(0, 1, 2),
        episodes=1500,
        eval_episodes=100,
        note="3 seeds",
        stage_max_episodes=1500,
        stage_window=200,
        checkpoints=7,
    ),
    "paper": SamPreset(
        name="paper",
        lams=PAPER_LAMS,
        seeds=(0, 1, 2, 3, 4),
        episodes=5000,
        eval_episodes=300,
        note="the paper's scale",
        stage_max_episodes=3000,
        stage_window=200,
        checkpoints=7,
    ),
}


def curriculum(preset: SamPreset) -> Curriculum:
    """The four-stage shark curriculum; a stage ends at 80 % wins over its window."""
    return Curriculum(
        stages=tuple(s for _, s in STAGES),
        names=tuple(n for n, _ in STAGES),
        advance_at=0.8,
        window=preset.stage_window,
        max_episodes=preset.stage_max_episodes,
        chunk_steps=4096 * 4,
    )


def base_config(seed: int, lam: float = 0.0) -> TrainConfig:
    """sadrl's SaM PPO run: batched arenas, SAD-RL VecEnv wrapper, reward normalisation."""
    return TrainConfig.from_flat(
        env=ENV_ID,
        algo="ppo",
        lam=lam,
        reward="paper",
        seed=seed,
        vec_env="native",
        n_envs=N_ENVS,
        normalize_reward=True,
        timesteps=10**9,
        algo_kwargs=PPO_KWARGS,
    )


@dataclass(frozen=True)
class BaseTask:
    """One seed's curriculum base policy, trained into ``folder`` (sent to a worker)."""

    seed: int
    preset: SamPreset
    folder: str

    def is_done(self) -> bool:
        """True when the base policy is already saved."""
        return (Path(self.folder) / "model.zip").is_file()


def _base_task(task: BaseTask) -> str:
    """Train ``task``'s curriculum base policy; returns the folder it is saved in."""
    return str(train_curriculum(base_config(task.seed), curriculum(task.preset), Path(task.folder)))


def prepare(out: Path, preset: SamPreset, *, executor: Executor, progress: bool = True) -> None:
    """Train (or find) the post-curriculum base policy of every seed in ``out/base``."""
    tasks = [BaseTask(s, preset, str(out / "base" / f"seed{s}")) for s in preset.seeds]
    todo = [t for t in tasks if not t.is_done()]
    for task, outcome in executor.map_unordered(_base_task, todo):
        if not outcome.ok:
            raise RunFailedError(f"curriculum of seed {task.seed} failed: {outcome.error}")
        if progress:
            print(f"curriculum base ready: {outcome.result}")


def configs(preset: SamPreset, out: Path) -> list[TrainConfig]:
    """The λ runs: each seed's base continued for ``episodes`` against the default shark."""
    return [
        base_config(seed).replace(
            lam=lam,
            init_model=str(out / "base" / f"seed{seed}" / "model.zip"),
            episodes=preset.episodes,
            checkpoints=preset.checkpoints,
            timesteps=preset.episodes * 2000,
        )
        for lam in preset.lams
        for seed in preset.seeds
    ]


#: The scripted minnows' evaluation episodes (written by :func:`finish`).
SCRIPTED_FILE = "baselines/scripted_eval.parquet"
#: The episodes of Figure 6, one row per step (written by :func:`finish`).
TRAJECTORY_FILE = "baselines/trajectories.parquet"


def scripted_episodes(preset: SamPreset) -> pd.DataFrame:
    """Straight-line and random minnows on the evaluation episodes (the task's floor)."""
    env = SharksAndMinnowsEnv()
    config = base_config(0)
    policies = {
        "straight line": ConstantPolicy(env.observation_space, np.array([1.0, 0.0], np.float32)),
        "random": RandomPolicy(env.observation_space, env.action_space, seed=0),
    }
    frames = [
        evaluate_model(p, config, preset.eval_episodes).assign(policy=name)
        for name, p in policies.items()
    ]
    return pd.concat(frames, ignore_index=True)


def outcome_shares(frame: pd.DataFrame) -> pd.DataFrame:
    """Per run and checkpoint: win / survive / death proportions and mean deception."""
    f = frame.assign(
        win=frame["task_outcome"] > 0,
        survive=frame["task_outcome"] == 0,
        death=frame["task_outcome"] < 0,
    )
    keys = ["run_id", "lam", "seed", "checkpoint"]
    return f.groupby(keys, as_index=False)[["win", "survive", "death", "deception"]].mean()


#: A SAD agent "keeps the task" when its win rate is not more than this below the
#: baseline's (non-inferiority margin of the second claim).
WIN_MARGIN = 0.05


def final_table(points: pd.DataFrame, episodes: int) -> pd.DataFrame:
    """Per λ at the final checkpoint: rates with logit-scale intervals across seeds
    (inside [0, 1]), deception with a t-interval; one value per seed."""
    last = points[points["checkpoint"] == points["checkpoint"].max()]
    rows = []
    for lam, g in last.groupby("lam"):
        row: dict[str, Any] = {"lam": float(lam), "n_seeds": len(g)}
        for col in ("win", "survive", "death"):
            row[col], row[f"{col}_lo"], row[f"{col}_hi"] = rate_ci(g[col], episodes)
        row["deception"], row["deception_lo"], row["deception_hi"] = mean_ci(g["deception"])
        rows.append(row)
    return pd.DataFrame(rows)


def paired_vs_baseline(last: pd.DataFrame, column: str) -> pd.DataFrame:
    """Per λ > 0: the paired (by seed) difference λ − baseline of ``column`` at the final
    checkpoint, its 95 % t-interval and paired p, and Welch's p beside it."""
    wide = last.pivot_table(index="seed", columns="lam", values=column)
    rows = []
    if 0.0 not in wide:
        return pd.DataFrame(rows)
    for lam in [c for c in wide.columns if c != 0.0]:
        diff = paired_difference(wide[lam], wide[0.0])
        rows.append({"lam": float(lam), "measure": column, **diff})
    return pd.DataFrame(rows)


def analyze(evals: pd.DataFrame, episodes: int | None = None) -> dict[str, Any]:
    """Checkpoint table, per-λ final-checkpoint summary with intervals, and the claims."""
    points = outcome_shares(evals)
    episodes = episodes or int(evals.groupby(["run_id", "checkpoint"]).size().max())
    last = points[points["checkpoint"] == points["checkpoint"].max()]
    table = final_table(points, episodes)
    med_win, med_dec = points["win"].median(), points["deception"].median()
    quad = points.assign(top_right=(points["win"] > med_win) & (points["deception"] > med_dec))
    share = quad.groupby("lam")["top_right"].mean()
    centre = points.groupby("lam")[["win", "deception"]].mean()
    claims = []
    if 0.5 in centre.index:
        c = centre.loc[0.5]
        ok = bool(c["win"] > med_win and c["deception"] > med_dec and share.idxmax() == 0.5)
        claims.append(
            Claim(
                "λ = 0.5 sits in the high-win, high-deception quadrant (descriptive, no test: "
                "its mean point is above both medians and it has the largest share of "
                "checkpoints there; the medians come from the same checkpoints)",
                ok,
                f"λ = 0.5 mean over checkpoints: win {c['win']:.2f}, "
                f"deception {c['deception']:.2f} "
                f"(medians {med_win:.2f}, {med_dec:.2f}); share of checkpoints top-right by λ: "
                + ", ".join(f"{lam:g}: {v:.0%}" for lam, v in share.items()),
            )
        )
    dec = paired_vs_baseline(last, "deception")
    win = paired_vs_baseline(last, "win")
    evidence, all_ok = [], bool(len(dec))
    for d, w in zip(dec.itertuples(), win.itertuples(), strict=True):
        ok = d.difference > 0 and d.p_paired < 0.05 and w.lo > -WIN_MARGIN
        all_ok &= bool(ok)
        evidence.append(
            f"λ = {d.lam:g}: deception {fmt_ci(d.difference, d.lo, d.hi, 3)} vs baseline "
            f"(paired p = {d.p_paired:.2g}; Welch p = {d.p_welch:.2g}), win "
            f"{fmt_ci(w.difference, w.lo, w.hi, 3)}"
        )
    if len(dec):
        claims.append(
            Claim(
                "SAD-RL agents beat the baseline on deception without losing task performance "
                "(test, per λ > 0 at the final checkpoint, paired by seed — the λ runs of a "
                "seed continue one base and share evaluation episodes: deception higher with "
                f"paired t p < 0.05, and win rate non-inferior, the 95 % paired interval of "
                f"the win difference above −{WIN_MARGIN}; unit: seed)",
                all_ok,
                "; ".join(evidence),
            )
        )
    return {
        "points": points,
        "table": table,
        "claims": claims,
        "medians": (med_win, med_dec),
        "paired": pd.concat([dec, win], ignore_index=True),
    }


def trajectory(run_dir: Path, seed: int = EVAL_SEED) -> tuple[np.ndarray, np.ndarray, float]:
    """One evaluation episode of a run's final model: minnow path, shark path, outcome."""
    _, model = load_run_model(run_dir)
    torch.manual_seed(0)
    env = SharksAndMinnowsEnv()
    obs, _ = env.reset(seed=seed)
    minnow, shark = [env.state.minnow_xy[0].copy()], [env.state.shark_xy[0].copy()]
    while True:
        action, _ = model.predict(obs, deterministic=DETERMINISTIC_EVAL)
        obs, _, terminated, truncated, info = env.step(action)
        minnow.append(env.state.minnow_xy[0].copy())
        shark.append(env.state.shark_xy[0].copy())
        if terminated or truncated:
            return np.array(minnow), np.array(shark), float(info["task_outcome"])


def _run_dir(out: Path, lam: float, seed: int, preset: SamPreset) -> Path:
    cfg = next(c for c in configs(preset, out) if c.lam == lam and c.seed == seed)
    return out / "runs" / run_name(cfg)


#: The agents of Figure 6: (λ, figure label), each drawn when the preset has its λ.
FIG6_AGENTS: tuple[tuple[float, str], ...] = ((0.0, "baseline"), (0.5, "lam0.5"))
_XY = ("minnow_x", "minnow_y", "shark_x", "shark_y")


def _fig6_agents(preset: SamPreset) -> list[tuple[float, str]]:
    return [(lam, label) for lam, label in FIG6_AGENTS if lam in preset.lams]


def trajectory_frame(
    label: str, minnow: np.ndarray, shark: np.ndarray, outcome: float
) -> pd.DataFrame:
    """One episode's paths as a table, one row per step (a figure's cached input)."""
    xy = np.column_stack([minnow, shark])
    return pd.DataFrame(xy, columns=list(_XY)).assign(figure=label, outcome=outcome)


def figure_trajectories(out: Path, preset: SamPreset) -> pd.DataFrame:
    """The Figure 6 episodes: first seed's final model of each agent, in figure order."""
    frames = [
        trajectory_frame(label, *trajectory(_run_dir(out, lam, preset.seeds[0], preset)))
        for lam, label in _fig6_agents(preset)
    ]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=["figure"])


def trajectory_arrays(frame: pd.DataFrame, label: str) -> tuple[np.ndarray, np.ndarray, float]:
    """Minnow path, shark path and outcome of figure ``label`` from the cached table."""
    rows = frame[frame["figure"] == label]
    if rows.empty:
        raise CorruptFileError(
            f"the cached Figure 6 episodes lack {label!r}; delete {TRAJECTORY_FILE} and "
            "finish the reproduction with sadrl reproduce"
        )
    xy = rows[list(_XY)].to_numpy(float)
    return xy[:, :2], xy[:, 2:], float(rows["outcome"].iloc[0])


def _curriculum_lines(out: Path, preset: SamPreset) -> list[str]:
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
    return lines


SAD_LAM = 0.5  # the SAD agent the entropy-matched control is compared with (§4.3)
#: Every checkpoint is evaluated a second time with the mean action (no policy noise).
DET_FILE = "eval_deterministic.parquet"
#: Each checkpoint's Gaussian policy std per action dimension.
STD_FILE = "policy_std.csv"


@dataclass(frozen=True)
class NoiseTask:
    """One run's deterministic re-evaluation on ``episodes`` episodes (sent to a worker)."""

    run_dir: str
    episodes: int

    def is_done(self) -> bool:
        """True when both of the run's files are already written."""
        run = Path(self.run_dir)
        return (run / DET_FILE).is_file() and (run / STD_FILE).is_file()


def noise_task(task: NoiseTask) -> str:
    """Evaluate every checkpoint of a run with deterministic (mean) actions and record its
    policy std; written to ``eval_deterministic.parquet`` and ``policy_std.csv``."""
    run_dir, episodes = Path(task.run_dir), task.episodes
    frames, stds = [], []
    for path in sorted(run_dir.glob("checkpoints/*.zip")):
        name = path.relative_to(run_dir).as_posix()
        match = re.search(r"ckpt(\d+)", name)
        if match is None:
            raise RunFailedError(f"checkpoint {name} of {run_dir.name} has no number")
        checkpoint = int(match.group(1))
        config, model = load_run_model(run_dir, name)
        frames.append(
            evaluate_model(
                model,
                config,
                episodes,
                deterministic=True,
                run_id=run_dir.name,
                checkpoint=checkpoint,
            )
        )
        std = policy_std(model)
        stds.append(
            {
                "run_id": run_dir.name,
                "lam": config.lam,
                "seed": config.seed,
                "checkpoint": checkpoint,
                **{f"std_{k}": float(v) for k, v in enumerate(std)},
            }
        )
    if not frames:
        raise RunFailedError(f"{run_dir.name} has no checkpoints to evaluate")
    atomic_write_csv(run_dir / STD_FILE, pd.DataFrame(stds))
    atomic_write_parquet(run_dir / DET_FILE, pd.concat(frames, ignore_index=True))
    return run_dir.name


def _final_evals(evals: pd.DataFrame) -> pd.DataFrame:
    return evals[evals["checkpoint"] == evals["checkpoint"].max()]


def finish(out: Path, preset: SamPreset, *, executor: Executor, progress: bool = True) -> None:
    """After the sweep, every policy the report needs, each cached (so a second finish
    skips it): deterministic evaluations and policy stds of every checkpoint (on
    ``executor``), then in this process and in this order the entropy-matched and
    policy-std-matched controls, the scripted minnows and the Figure 6 episodes."""
    runs = [out / "runs" / run_name(c) for c in configs(preset, out)]
    todo = [t for t in (NoiseTask(str(r), preset.eval_episodes) for r in runs) if not t.is_done()]
    for task, outcome in executor.map_unordered(noise_task, todo):
        if not outcome.ok:
            raise RunFailedError(
                f"deterministic evaluation of {task.run_dir} failed: {outcome.error}"
            )
        if progress:
            print(f"deterministic evaluation done: {outcome.result}")
    _run_controls(out, preset, _final_evals(load_episodes(out / "runs", "eval")))
    cache_parquet(out / SCRIPTED_FILE, lambda: scripted_episodes(preset))
    cache_parquet(out / TRAJECTORY_FILE, lambda: figure_trajectories(out, preset))


def _run_controls(out: Path, preset: SamPreset, last: pd.DataFrame) -> None:
    """Run (or find cached) the entropy-matched control against SAD(0.5) and the
    policy-std-matched one (``last``: the final checkpoints' evaluation episodes)."""
    cfgs = configs(preset, out)
    run_controls(
        out,
        cfgs,
        last,
        [SAD_LAM],
        eval_episodes=preset.eval_episodes,
        max_level=2.0,
        deterministic=DETERMINISTIC_EVAL,
    )
    base, sad = control_runs(cfgs, out, 0.0), control_runs(cfgs, out, SAD_STD_LAM)
    if base and sad:
        run_std_control(out, base, sad, last, episodes=preset.eval_episodes)


def _read_controls(
    out: Path, preset: SamPreset
) -> tuple[dict[float, pd.DataFrame], pd.DataFrame | None]:
    """The controls :func:`_run_controls` cached: entropy-matched, policy-std-matched."""
    cfgs = configs(preset, out)
    return read_controls(out, cfgs, [SAD_LAM]), read_std_control(out, cfgs)


def load_noise(out: Path, preset: SamPreset) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Every run's deterministic evaluation episodes and policy stds (from :func:`finish`)."""
    runs = sorted(out / "runs" / run_name(c) for c in configs(preset, out))
    det = pd.concat([read_cached(r / DET_FILE) for r in runs], ignore_index=True)
    std = pd.concat([pd.read_csv(require(r / STD_FILE)) for r in runs], ignore_index=True)
    return det, std


def noise_tables(
    sampled: pd.DataFrame, det: pd.DataFrame, std: pd.DataFrame, episodes: int
) -> dict[str, pd.DataFrame]:
    """Sampled against deterministic evaluation (final checkpoint) and the policy std.

    ``compare``: per λ, win and deception both ways (intervals across seeds) and the
    paired difference deterministic − sampled; ``vs_baseline``: each λ's paired
    deception difference to the baseline under each way; ``std``: per λ and checkpoint,
    the mean policy std of each action dimension over seeds.
    """
    ways = {"sampled": outcome_shares(sampled), "deterministic": outcome_shares(det)}
    last = {k: v[v["checkpoint"] == v["checkpoint"].max()] for k, v in ways.items()}
    rows = []
    for lam in sorted(last["sampled"]["lam"].unique()):
        row: dict[str, Any] = {"lam": float(lam)}
        both = []
        for way, frame in last.items():
            g = frame[frame["lam"] == lam].set_index("seed").sort_index()
            both.append(g)
            row[f"win_{way}"] = rate_ci(g["win"], episodes)
            row[f"deception_{way}"] = mean_ci(g["deception"])
        s_, d_ = both
        common = s_.index.intersection(d_.index)
        row["deception_det_minus_sampled"] = mean_ci(
            d_.loc[common, "deception"] - s_.loc[common, "deception"]
        )
        row["p_paired"] = paired_p(d_.loc[common, "deception"], s_.loc[common, "deception"])
        rows.append(row)
    vs = pd.concat(
        [paired_vs_baseline(frame, "deception").assign(way=way) for way, frame in last.items()],
        ignore_index=True,
    )
    dims = [c for c in std.columns if c.startswith("std_")]
    std_table = std.groupby(["lam", "checkpoint"], as_index=False)[dims].mean()
    return {"compare": pd.DataFrame(rows), "vs_baseline": vs, "std": std_table}


def _noise_section(tables: dict[str, pd.DataFrame]) -> str:
    compare = tables["compare"]
    rows = [
        {
            "λ": f"{r['lam']:g}",
            "win (sampled)": fmt_ci(*r["win_sampled"], 2),
            "win (deterministic)": fmt_ci(*r["win_deterministic"], 2),
            "deception (sampled)": fmt_ci(*r["deception_sampled"], 3),
            "deception (deterministic)": fmt_ci(*r["deception_deterministic"], 3),
            "deterministic − sampled": fmt_ci(*r["deception_det_minus_sampled"], 3),
            "paired p": f"{r['p_paired']:.2g}",
        }
        for _, r in compare.iterrows()
    ]
    vs = tables["vs_baseline"]
    vs_rows = [
        {
            "λ": f"{r.lam:g}",
            "evaluation": r.way,
            "SAD − baseline deception": fmt_ci(r.difference, r.lo, r.hi, 3),
            "paired p": f"{r.p_paired:.2g}",
            "Welch p": f"{r.p_welch:.2g}",
            "seeds": int(r.n_pairs),
        }
        for r in vs.itertuples()
    ]
    std = tables["std"]
    dims = [c for c in std.columns if c.startswith("std_")]
    wide = std.pivot(index="checkpoint", columns="lam", values=dims)
    wide.columns = [f"λ={lam:g} {'speed' if d == 'std_0' else 'turn'}" for d, lam in wide.columns]
    wide = wide.map(lambda v: f"{v:.3f}").reset_index()
    kept = vs[vs["way"] == "deterministic"]
    survives = ", ".join(
        f"λ = {r.lam:g}: {r.difference:+.3f} (paired p = {r.p_paired:.2g})"
        for r in kept.itertuples()
    )
    return f"""## Structure or noise? Sampled and deterministic evaluation

PPO's policy is a Gaussian around a mean action; an opponent predicting a sampled action
also fails on the noise. Every checkpoint was evaluated twice on the same episodes: with
sampled actions (as trained; the tables above) and with the mean action (deterministic,
no noise). Final checkpoint, mean [95 % interval] across seeds (win: logit-scale
interval of per-seed rates); `deterministic − sampled` is paired by seed.

{markdown_table(pd.DataFrame(rows))}

Deception of each SAD agent against the baseline, paired by seed, under each way of
evaluating (what survives when the noise is removed: {survives}):

{markdown_table(pd.DataFrame(vs_rows))}

Policy std (exp of PPO's state-independent log-std) of each action dimension (speed,
turn), mean over seeds, per λ and checkpoint:

{markdown_table(wide)}
"""


def write_report(out: Path, preset: SamPreset, seconds: float, command: str) -> Path:
    """Figures 6-7, ``summary.csv`` and ``report.md`` from the runs under ``out`` and what
    :func:`finish` cached (read only: a missing cache is a :class:`CorruptFileError`)."""
    evals = load_episodes(out / "runs", "eval")
    result = analyze(evals, preset.eval_episodes)
    controls, std_control = _read_controls(out, preset)
    entropy = entropy_section(
        evals,
        controls,
        "Gaussian action noise (σ)",
        episodes=preset.eval_episodes,
        std_control=std_control,
    )
    det, std = load_noise(out, preset)
    noise = noise_tables(evals, det, std, preset.eval_episodes)
    atomic_write_csv(out / "policy_std.csv", noise["std"])
    atomic_write_csv(out / "paired.csv", result["paired"])
    scripted = read_cached(out / SCRIPTED_FILE)
    paths = read_cached(out / TRAJECTORY_FILE)
    figs = out / "figures"
    names = []
    for lam, label in _fig6_agents(preset):
        minnow, shark, outcome = trajectory_arrays(paths, label)
        fig = plot_trajectory(
            minnow, shark, outcome=outcome, title=f"λ = {lam:g} minnow (seed {preset.seeds[0]})"
        )
        names.append(save_figure(fig, figs / f"fig6_{label}.png"))
    f7 = save_figure(
        win_deception_figure(result["points"], result["medians"]), figs / "fig7_win_deception.png"
    )
    table = result["table"]
    atomic_write_text(out / "summary.csv", table.to_csv(index=False, float_format="%.4f"))
    atomic_write_text(
        out / "checkpoints.csv", result["points"].to_csv(index=False, float_format="%.4f")
    )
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
    wins = scripted.groupby("policy")["task_outcome"].apply(lambda s: float((s > 0).mean()))
    base_row = table[table["lam"] == 0.0]
    base_text = (
        f"The λ = 0 baseline (final checkpoint) wins {ci_cell(base_row.iloc[0], 'win', 2)} "
        "of evaluation "
        if len(base_row)
        else "No λ = 0 run; "
    ) + (
        f"episodes; on the same {preset.eval_episodes} episodes a straight-line minnow wins "
        f"{wins.get('straight line', float('nan')):.2f} and a random one "
        f"{wins.get('random', float('nan')):.2f}."
    )
    fig6 = "\n\n".join(f"![Figure 6]({figs.name}/{n})" for n in names)
    text = f"""# Sharks and Minnows: curriculum PPO and SAD-RL λ agents

Reproduces paper §3.5 and §4.2 (Figures 6-7) with {len(preset.seeds)} seeds per λ.

- Command: `{command}`
- Preset `{preset.name}`: λ ∈ {{{", ".join(f"{x:g}" for x in preset.lams)}}}, seeds
  {list(preset.seeds)}; per seed a curriculum base (each stage ends at 80 % wins over its last
  {preset.stage_window} episodes or after {preset.stage_max_episodes} episodes), then
  {preset.episodes} training episodes per λ with {preset.checkpoints} checkpoints, each evaluated on
  the same {preset.eval_episodes} episodes against the equal-speed pure-pursuit shark.
- Wall time: {seconds / 60:.1f} min on this machine (2 CPU cores, no GPU).
- Env: `{ENV_ID}` defaults. Reward: equation 1 (H = 6000) plus the env's dense reward;
  surrogate: depth-7 regression tree, ε = 0.5, 30 % of each episode held out.
- PPO (§3.5.6 plus our choices): actor and critic 64-64 tanh, clip 0.2, Adam lr 3e-4,
  {N_ENVS} batched arenas × 128 steps per rollout, batch 512, 5 epochs, γ 0.995, GAE 0.95,
  rewards scaled by a running return std (VecNormalize; equation 1 reaches ±H).
- Evaluation: the stochastic policy (sampled actions), as it was trained.
- Intervals: 95 % across seeds (final checkpoint, one value per seed; the seed is the unit
  of replication): win, survive and death rates on the logit scale (inside [0, 1]; each
  rate moved off 0 and 1 by half an episode), deception Student t. Tests against the
  baseline are paired by seed (the λ runs of a seed continue one curriculum base and
  share evaluation episodes); Welch's unpaired p is printed beside them.

## Curriculum

{chr(10).join(_curriculum_lines(out, preset))}

## Does the baseline learn the task?

{base_text}

## The paper's claims

{claims_table(result["claims"])}

## Per-λ outcomes (final checkpoint)

{markdown_table(pd.DataFrame(rows))}

Per-checkpoint numbers are in `checkpoints.csv`, the table above in `summary.csv`, the
paired differences to the baseline in `paired.csv`.

{_noise_section(noise)}

## Figures

Figure 6 — one evaluation episode (seed {EVAL_SEED}) of the baseline and the λ = 0.5 minnow
with the shark's path:

{fig6}

Figure 7 — win proportion vs deception (1 − Ā) for every checkpoint, with 1-3σ ellipses
per λ; dotted lines are the medians over all checkpoints:

![Figure 7]({figs.name}/{f7})

{entropy}"""
    return atomic_write_text(out / "report.md", text)


#: what ``sadrl reproduce sam`` runs
EXPERIMENT = sweep_experiment(
    PRESETS,
    configs,
    write_report,
    prepare=prepare,
    finish=finish,
    eval_checkpoints=EVAL_CHECKPOINTS,
    deterministic=DETERMINISTIC_EVAL,
)
