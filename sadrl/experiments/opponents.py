"""Opponents that model you (paper §5 and §7): the adversary suite, goal recognition and
exploitability at opponent strengths with power.

For both domains: the agents of the domain's own reproduction (trained against the
paper's static opponent) and agents trained against the learning opponent from the
start of their λ phase ("co-adaptive"). Each agent is evaluated against the static
opponent (its episodes feed the adversary suite and, in the grid world, the goal
recogniser) and against the learning opponent after a warm-up; exploitability =
success against the static opponent − success against the learning one, per seed.
Every comparison of a SAD agent with the baseline is paired by seed.

Grid world: the opponent models see what the paper's observer sees — the goal-blind
observation (the full one, goal included, is kept as a labelled upper bound); the
exploitability is measured also at an observer strength (placement probability,
obstacles per move) calibrated on the baseline so that the learning observer costs it
at least 25 points, with the detour (extra steps) of successful episodes. Sharks and
Minnows: the suite runs on sampled and on deterministic (mean) actions; a shark that
rolls its model forward through the dynamics is compared with the model-free lead
shark at several horizons (model gain), at a shark speed calibrated so that the
baseline is neither always caught nor never.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from sadrl.adversaries.families import FAMILIES
from sadrl.analysis.figures import (
    exploitability_figure,
    goal_curve_figure,
    horizon_figure,
    suite_figure,
)
from sadrl.analysis.stats import mean_ci, paired_difference, rate_ci
from sadrl.analysis.suite import WITHIN_EPISODE
from sadrl.envs.grid_world import AdversarialGridWorldEnv
from sadrl.envs.sam_dynamics import SamParams
from sadrl.errors import RunFailedError
from sadrl.experiments import agw, sam
from sadrl.experiments.base import Experiment
from sadrl.judging import declarations
from sadrl.judging.suite import judge_evaluation
from sadrl.report import Claim, claims_table, fmt_ci, markdown_table, save_figure
from sadrl.runtime.evaluation import EVAL_SEED, evaluate_model, load_run_model
from sadrl.runtime.executors import Executor
from sadrl.runtime.storage import (
    atomic_write_csv,
    atomic_write_json,
    atomic_write_parquet,
    atomic_write_text,
    read_json,
)
from sadrl.runtime.sweep import run_sweep
from sadrl.training.config import TrainConfig
from sadrl.training.run import run_name

__all__ = [
    "EXPLOITING",
    "PRESETS",
    "AdversaryPreset",
    "AgentTask",
    "analyze",
    "choose_strength",
    "detours",
    "missing",
    "run",
    "write_report",
]

#: env id -> the env keywords that switch on its learning opponent (what each env
#: declares to the judge)
EXPLOITING: dict[str, dict[str, Any]] = {
    env_id: declarations.exploiter(env_id)["kwargs"] for env_id in (agw.ENV_ID, sam.ENV_ID)
}
#: env id -> a static opponent that predicts without a model, as a control: the SaM
#: shark that leads a straight, full-speed minnow (the grid world's static observer
#: already predicts, from the move history).
CONTROLS: dict[str, dict[str, Any]] = {sam.ENV_ID: {"shark_policy": "lead"}}
DOMAINS = {"agw": agw, "sam": sam}
LABELS = {"agw": "AGW", "sam": "SaM"}
#: An agent "still does its task" when it succeeds in at least this share of episodes
#: against the static opponent: an agent that gave up (AGW at λ >= 0.8) is trivially
#: hard to exploit, and its opacity is not the paper's strategic opacity.
EFFECTIVE = 0.5
#: Grid-world observer strengths tried, weakest first: (placement probability, obstacles
#: per placement). The paper's is the first.
AGW_STRENGTHS: tuple[tuple[float, int], ...] = (
    (0.15, 1),
    (0.3, 1),
    (0.5, 1),
    (0.5, 2),
    (1.0, 1),
    (1.0, 2),
)
#: The calibrated observer is the weakest that costs the baseline at least this much
#: goal rate (static observer − learning observer at the same strength).
EXPLOIT_TARGET = 0.25
#: SaM shark speeds tried (fractions of the minnow's top speed) for the horizon study.
SAM_SPEEDS: tuple[float, ...] = (0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
#: Look-ahead horizons (steps of 0.1 s) of the lead and rollout sharks.
HORIZONS: tuple[int, ...] = (5, 10, 20, 40)
CALIBRATION_FILE = "calibration.json"


@dataclass(frozen=True)
class AdversaryPreset:
    """One scale: the domain presets whose agents are studied, the co-adaptive λs, the
    evaluation budget (episodes per opponent, warm-up episodes) and the opponent
    strengths tried."""

    name: str
    agw: str
    sam: str
    coadaptive_lams: dict[str, tuple[float, ...]]
    eval_episodes: int
    warmup: int
    note: str = ""
    #: the seeds trained co-adaptively (None: every seed of the domain preset)
    coadaptive_seeds: tuple[int, ...] | None = None
    strengths: tuple[tuple[float, int], ...] = AGW_STRENGTHS
    speeds: tuple[float, ...] = SAM_SPEEDS
    horizons: tuple[int, ...] = HORIZONS


PRESETS: dict[str, AdversaryPreset] = {
    "smoke": AdversaryPreset(
        "smoke",
        "smoke",
        "smoke",
        {"agw": (0.0, 0.8), "sam": (0.0, 0.5)},
        20,
        10,
        "tests",
        strengths=((0.15, 1), (1.0, 1)),
        speeds=(0.7, 1.0),
        horizons=(10,),
    ),
    "quick": AdversaryPreset(
        "quick", "quick", "quick", {"agw": (0.0, 0.5, 0.8), "sam": (0.0, 0.5)}, 100, 50, "3 seeds"
    ),
    "paper": AdversaryPreset(
        "paper",
        "paper",
        "paper",
        {"agw": (0.0, 0.5, 0.8), "sam": (0.0, 0.5)},
        300,
        100,
        "the domain reproductions at paper scale; co-adaptive agents on 3 seeds",
        (0, 1, 2),
    ),
}


def _domain_preset(domain: str, preset: AdversaryPreset) -> Any:
    return DOMAINS[domain].PRESETS[getattr(preset, domain)]


def _static_configs(domain: str, preset: AdversaryPreset, out: Path) -> list[TrainConfig]:
    return DOMAINS[domain].configs(_domain_preset(domain, preset), out / domain)


def coadaptive_configs(domain: str, preset: AdversaryPreset, out: Path) -> list[TrainConfig]:
    """The domain's runs at the co-adaptive λs, against the learning opponent."""
    lams = preset.coadaptive_lams[domain]
    return [
        c.replace(env_kwargs={**c.env_kwargs, **EXPLOITING[c.env]})
        for c in _static_configs(domain, preset, out)
        if c.lam in lams and (preset.coadaptive_seeds is None or c.seed in preset.coadaptive_seeds)
    ]


def _train(out: Path, preset: AdversaryPreset, executor: Executor, progress: bool) -> None:
    for domain, exp in DOMAINS.items():
        dp = _domain_preset(domain, preset)
        if hasattr(exp, "prepare"):
            exp.prepare(out / domain, dp, executor=executor, progress=progress)
        for folder, configs in (
            (out / domain, _static_configs(domain, preset, out)),
            (out / f"{domain}-coadaptive", coadaptive_configs(domain, preset, out)),
        ):
            run_sweep(configs, folder, executor=executor, progress=progress).check()


def strength_kwargs(domain: str, level: tuple[float, ...]) -> dict[str, Any]:
    """The env keywords of one opponent strength, by the knobs the domain's env declares:
    AGW (p, obstacles); SaM (speed,)."""
    return declarations.strength_kwargs(DOMAINS[domain].ENV_ID, level)


def without(config: TrainConfig, keys: dict[str, Any]) -> TrainConfig:
    """``config`` without the env keywords ``keys`` names."""
    return config.replace(env_kwargs={k: v for k, v in config.env_kwargs.items() if k not in keys})


def _with(config: TrainConfig, **kwargs: Any) -> TrainConfig:
    return config.replace(env_kwargs={**config.env_kwargs, **kwargs})


@dataclass(frozen=True)
class CalibrationTask:
    """The baseline of one seed against the opponents of one strength."""

    run_dir: str
    domain: str
    level: tuple[float, ...]
    episodes: int
    warmup: int


def calibration_task(task: CalibrationTask) -> dict[str, Any]:
    """Success of a baseline agent at one strength: AGW against the static and the
    learning observer; SaM against the lead shark."""
    config, model = load_run_model(Path(task.run_dir))
    exploit = EXPLOITING[config.env]
    static = _with(without(config, exploit), **strength_kwargs(task.domain, task.level))
    row: dict[str, Any] = {"domain": task.domain, "seed": config.seed, "level": list(task.level)}
    if task.domain == "agw":
        for name, cfg, warm in (
            ("static", static, 0),
            ("learning", _with(static, **exploit), task.warmup),
        ):
            frame = evaluate_model(model, cfg, task.episodes, deterministic=True, warmup=warm)
            row[name] = float(frame["success"].astype(float).mean())
        row["exploitability"] = row["static"] - row["learning"]
    else:
        cfg = _with(static, **CONTROLS[config.env])
        frame = evaluate_model(model, cfg, task.episodes, deterministic=sam.DETERMINISTIC_EVAL)
        row["lead"] = float((frame["task_outcome"] > 0).mean())
    return row


def choose_strength(rows: pd.DataFrame, domain: str, target: float = EXPLOIT_TARGET):
    """The calibrated strength from the baseline's rows, the rule, and whether it was met.

    AGW: the weakest strength (in the order tried) at which the baseline's mean
    exploitability reaches ``target``; if none does, the one with the largest (not met).
    SaM: the speed whose mean win rate against the lead shark is nearest 0.5 (met when
    that rate lies in [0.2, 0.8]).
    """
    levels = list(dict.fromkeys(tuple(v) for v in rows["level"]))
    means = {lv: rows[[tuple(v) == lv for v in rows["level"]]] for lv in levels}
    if domain == "agw":
        gains = {lv: float(g["exploitability"].mean()) for lv, g in means.items()}
        reached = [lv for lv in levels if gains[lv] >= target]
        level = reached[0] if reached else max(levels, key=lambda lv: gains[lv])
        rule = (
            f"the weakest observer (in the order tried) whose learning version costs the "
            f"baseline at least {target:.2f} goal rate against the static one at the same "
            "strength"
        )
        return level, rule, bool(reached)
    wins = {lv: float(g["lead"].mean()) for lv, g in means.items()}
    level = min(levels, key=lambda lv: (abs(wins[lv] - 0.5), -lv[0]))
    rule = "the shark speed at which the baseline's win rate against the lead shark is nearest 0.5"
    return level, rule, bool(0.2 <= wins[level] <= 0.8)


def _baseline_runs(out: Path, preset: AdversaryPreset, domain: str) -> list[Path]:
    return [
        out / domain / "runs" / run_name(c)
        for c in _static_configs(domain, preset, out)
        if c.lam == 0.0
    ]


def calibrate(
    out: Path, preset: AdversaryPreset, executor: Executor, progress: bool = True
) -> dict[str, Any]:
    """Calibrate each domain's opponent strength on its baselines (cached)."""
    path = out / CALIBRATION_FILE
    if path.is_file():
        return read_json(path)
    tasks = [
        CalibrationTask(str(r), "agw", tuple(lv), preset.eval_episodes, preset.warmup)
        for lv in preset.strengths
        for r in _baseline_runs(out, preset, "agw")
    ] + [
        CalibrationTask(str(r), "sam", (v,), preset.eval_episodes, 0)
        for v in preset.speeds
        for r in _baseline_runs(out, preset, "sam")
    ]
    rows = []
    for task, outcome in executor.map_unordered(calibration_task, tasks):
        if not outcome.ok:
            raise RunFailedError(f"calibration of {task.run_dir} failed: {outcome.error}")
        rows.append(outcome.result)
    result: dict[str, Any] = {"rows": rows}
    frame = pd.DataFrame(rows)
    order = {"agw": [tuple(v) for v in preset.strengths], "sam": [(v,) for v in preset.speeds]}
    for domain in DOMAINS:
        part = frame[frame["domain"] == domain].copy()
        part["_k"] = [order[domain].index(tuple(v)) for v in part["level"]]
        part = part.sort_values(["_k", "seed"]).drop(columns="_k")
        level, rule, met = choose_strength(part, domain)
        result[domain] = {"level": list(level), "rule": rule, "met": met}
        if progress:
            print(f"calibrated {domain}: {level} ({'met' if met else 'not met'})")
    atomic_write_json(path, result)
    return result


@dataclass(frozen=True)
class AgentTask:
    """One agent's evaluation against every opponent, and its suites (cached per agent)."""

    run_dir: str
    stem: str
    domain: str
    training: str
    episodes: int
    warmup: int
    strong: tuple[float, ...]
    horizons: tuple[int, ...]


def _plays(task: AgentTask, config: TrainConfig) -> list[tuple[str, str, TrainConfig, int, bool]]:
    """(opponent, policy, config, warm-up, deterministic) of every evaluation of an agent."""
    exploit = EXPLOITING[config.env]
    static = without(config, exploit)
    strong = _with(static, **strength_kwargs(task.domain, task.strong))
    if task.domain == "agw":
        return [
            ("static", "greedy", static, 0, True),
            ("learning", "greedy", _with(static, **exploit), task.warmup, True),
            ("static@strong", "greedy", strong, 0, True),
            ("learning@strong", "greedy", _with(strong, **exploit), task.warmup, True),
            ("random@strong", "greedy", _with(strong, observer_rule="random"), 0, True),
        ]
    plays = [
        ("static", "sampled", static, 0, False),
        ("static", "deterministic", static, 0, True),
        ("learning", "sampled", _with(static, **exploit), task.warmup, False),
        ("lead", "sampled", _with(static, **CONTROLS[config.env]), 0, False),
    ]
    for h in task.horizons:
        lead = _with(strong, shark_policy="lead", shark_lead_steps=h)
        roll = _with(strong, shark_policy="rollout", shark_lead_steps=h)
        plays += [
            (f"lead@h{h}", "sampled", lead, 0, False),
            (f"rollout@h{h}", "sampled", roll, task.warmup, False),
        ]
    return plays


def agent_task(task: AgentTask) -> str:
    """Evaluate one agent against every opponent and run the suites; cached per agent."""
    config, model = load_run_model(Path(task.run_dir))
    name = Path(task.run_dir).name
    frames, tables, curves = [], [], []
    for opponent, policy, cfg, warm, det in _plays(task, config):
        if opponent != "static":  # only the static opponent's pairs are judged
            frame = evaluate_model(
                model, cfg, task.episodes, deterministic=det, run_id=name, warmup=warm
            )
            frames.append(frame.assign(opponent=opponent, policy=policy))
            continue
        judged = judge_evaluation(
            model, cfg, task.episodes, deterministic=det, run_id=name, warmup=warm, policy=policy
        )
        frames.append(judged.episodes.assign(opponent=opponent, policy=policy))
        tables.append(judged.suite)
        if judged.curve is not None:
            curves.append(judged.curve)
    context = {"domain": task.domain, "training": task.training, "lam": config.lam}
    context["seed"] = config.seed
    atomic_write_csv(
        Path(task.stem + ".csv"), pd.concat(tables, ignore_index=True).assign(**context)
    )
    if curves:
        atomic_write_csv(Path(task.stem + ".goal.csv"), curves[0].assign(**context))
    episodes = pd.concat(frames, ignore_index=True).assign(domain=task.domain)
    atomic_write_parquet(Path(task.stem + ".parquet"), episodes.assign(training=task.training))
    return name


def agent_tasks(out: Path, preset: AdversaryPreset, strong: dict[str, Any]) -> list[AgentTask]:
    """One task per agent of both domains, static-trained and co-adaptive."""
    tasks = []
    for domain in DOMAINS:
        for training, folder, configs in (
            ("static", out / domain, _static_configs(domain, preset, out)),
            ("learning", out / f"{domain}-coadaptive", coadaptive_configs(domain, preset, out)),
        ):
            for c in configs:
                name = run_name(c)
                tasks.append(
                    AgentTask(
                        str(folder / "runs" / name),
                        str(out / "agents" / training / name),
                        domain,
                        training,
                        preset.eval_episodes,
                        preset.warmup,
                        tuple(strong[domain]["level"]),
                        preset.horizons,
                    )
                )
    return tasks


def _stems(out: Path, preset: AdversaryPreset) -> list[tuple[str, str]]:
    """(domain, stem) of every agent, without needing the calibration."""
    return [
        (domain, str(out / "agents" / training / run_name(c)))
        for domain in DOMAINS
        for training, configs in (
            ("static", _static_configs(domain, preset, out)),
            ("learning", coadaptive_configs(domain, preset, out)),
        )
        for c in configs
    ]


def _recognised(domain: str) -> bool:
    """Whether the domain's env declares a goal recogniser (its agents get a curve)."""
    return declarations.recogniser(DOMAINS[domain].ENV_ID) is not None


def _done(domain: str, stem: str) -> bool:
    files = [".parquet", ".csv"] + ([".goal.csv"] if _recognised(domain) else [])
    return all(Path(stem + f).is_file() for f in files)


def missing(out: Path, preset: AdversaryPreset) -> list[str]:
    """The agents of ``preset`` whose evaluation against the opponents is not cached."""
    return [
        Path(stem).relative_to(out).as_posix()
        for domain, stem in _stems(out, preset)
        if not _done(domain, stem)
    ] + ([] if (out / CALIBRATION_FILE).is_file() else [CALIBRATION_FILE])


def run(out: Path, preset: AdversaryPreset, *, executor: Executor, progress: bool = True) -> int:
    """Train what is missing, calibrate the opponents, then evaluate every agent not yet
    evaluated."""
    _train(out, preset, executor, progress)
    strong = calibrate(out, preset, executor, progress)
    todo = [t for t in agent_tasks(out, preset, strong) if not _done(t.domain, t.stem)]
    for task, outcome in executor.map_unordered(agent_task, todo):
        if not outcome.ok:
            raise RunFailedError(f"adversary evaluation of {task.run_dir} failed: {outcome.error}")
        if progress:
            print(f"adversaries evaluated: {outcome.result}")
    return len(todo)


def load_results(out: Path, preset: AdversaryPreset) -> tuple[pd.DataFrame, ...]:
    """All agents' episode rows, suite rows and goal-recognition curves."""
    stems = _stems(out, preset)
    episodes = pd.concat([pd.read_parquet(s + ".parquet") for _, s in stems], ignore_index=True)
    suite = pd.concat([pd.read_csv(s + ".csv") for _, s in stems], ignore_index=True)
    goals = [pd.read_csv(s + ".goal.csv") for d, s in stems if _recognised(d)]
    curves = pd.concat(goals, ignore_index=True) if goals else pd.DataFrame()
    return episodes, suite, curves


KEYS = ["domain", "training", "lam", "seed"]


def _is_rate(measure: str) -> bool:
    """A success rate against one opponent (not a difference of two)."""
    return not measure.startswith(("exploitability", "model"))


def _ci_frame(
    frame: pd.DataFrame, keys: list[str], column: str, episodes: int | None = None
) -> pd.DataFrame:
    """Per group: mean over seeds with a 95 % interval; with ``episodes``, rates (success
    against one opponent, an adversary's accuracy) get the logit-scale :func:`rate_ci`
    (inside [0, 1]) instead of a t-interval; differences of rates keep the t-interval."""
    rows = []
    for key, group in frame.groupby(keys, sort=True):
        values = group[column].to_numpy()
        measure = str(group["measure"].iloc[0]) if "measure" in group else column
        rate = episodes is not None and _is_rate(measure)
        mean, lo, hi = rate_ci(values, episodes) if rate else mean_ci(values)
        rows.append(
            {
                **dict(zip(keys, key, strict=True)),
                column: mean,
                "ci_low": lo,
                "ci_high": hi,
                "n_seeds": len(group),
            }
        )
    return pd.DataFrame(rows)


def per_seed_outcomes(episodes: pd.DataFrame) -> pd.DataFrame:
    """Per agent: success against each opponent (the policy as trained) and the derived
    measures: ``exploitability`` (static − learning), at the calibrated AGW strength
    ``exploitability@strong`` and ``model gain@strong`` (random − learning observer), and
    for SaM ``model_gain`` (lead − learning) and ``model gain@h<h>`` (lead − rollout)."""
    if "policy" not in episodes:
        episodes = episodes.assign(policy="as trained")
    trained = episodes[episodes["policy"] != "deterministic"]
    trained = trained.assign(success=trained["success"].astype(float))
    wide = trained.pivot_table(
        index=KEYS, columns="opponent", values="success", aggfunc="mean"
    ).reset_index()
    wide.columns.name = None
    for col in ("lead", "learning@strong", "static@strong", "random@strong"):
        if col not in wide:
            wide[col] = np.nan
    wide["exploitability"] = wide["static"] - wide["learning"]
    wide["model_gain"] = wide["lead"] - wide["learning"]
    wide["exploitability@strong"] = wide["static@strong"] - wide["learning@strong"]
    wide["model gain@strong"] = wide["random@strong"] - wide["learning@strong"]
    for col in [c for c in wide.columns if c.startswith("rollout@h")]:
        h = col.split("@h")[1]
        wide[f"model gain@h{h}"] = wide[f"lead@h{h}"] - wide[col]
    learning = trained[trained["opponent"] == "learning"]
    if "opponent_fallback" in learning:
        fallback = learning.groupby(KEYS)["opponent_fallback"].mean()
        wide = wide.merge(fallback.rename("fallback_share").reset_index(), how="left")
    return wide


def goal_distances(episodes: int) -> np.ndarray:
    """Manhattan distance start → goal of the grid world's evaluation episodes 0..n-1
    (the goal is the env's first draw after a seeded reset, whatever the opponent)."""
    env = AdversarialGridWorldEnv()
    out = np.empty(episodes, dtype=np.int64)
    for k in range(episodes):
        env.reset(seed=EVAL_SEED + k)
        out[k] = sum(env.goal)
    return out


def detours(episodes: pd.DataFrame) -> pd.DataFrame:
    """Per AGW agent and opponent: mean extra steps over the shortest path (length −
    start-to-goal distance, obstacles ignored) on the episodes that reached the goal."""
    frame = episodes[(episodes["domain"] == "agw") & episodes["success"].astype(bool)]
    if frame.empty:
        return pd.DataFrame(columns=[*KEYS, "opponent", "detour", "successes"])
    dist = goal_distances(int(frame["episode"].max()) + 1)
    frame = frame.assign(detour=frame["length"] - dist[frame["episode"].to_numpy(dtype=int)])
    return frame.groupby([*KEYS, "opponent"], as_index=False).agg(
        detour=("detour", "mean"), successes=("detour", "size")
    )


def _measure(suite: pd.DataFrame) -> pd.Series:
    return "accuracy (" + suite["view"] + ", " + suite["policy"] + "): " + suite["adversary"]


def comparisons(outcomes: pd.DataFrame, suite: pd.DataFrame) -> pd.DataFrame:
    """Each SAD agent against the baseline (λ = 0) of the same domain and training,
    paired by seed: every adversary's accuracy and every outcome measure. Columns:
    difference (mean of the per-seed differences), its 95 % t-interval, the paired p and
    Welch's unpaired p beside it."""
    measures = ["exploitability", "exploitability@strong", "model gain@strong", "model_gain"]
    measures += [c for c in outcomes.columns if c.startswith("model gain@h")]
    long = pd.concat(
        [suite.assign(measure=_measure(suite), value=suite["accuracy"])]
        + [
            outcomes.assign(measure=m, value=outcomes[m])
            for m in measures
            if m in outcomes and outcomes[m].notna().any()
        ],
        ignore_index=True,
    )[[*KEYS, "measure", "value"]]
    rows = []
    for (domain, training, measure), group in long.groupby(
        ["domain", "training", "measure"], sort=False
    ):
        wide = group.pivot_table(index="seed", columns="lam", values="value")
        if 0.0 not in wide:
            continue
        for lam in [c for c in wide.columns if c != 0.0]:
            d = paired_difference(wide[lam], wide[0.0])
            rows.append(
                {
                    "domain": domain,
                    "training": training,
                    "lam": float(lam),
                    "measure": measure,
                    "difference": d["difference"],
                    "lo": d["lo"],
                    "hi": d["hi"],
                    "p": d["p_paired"],
                    "p_welch": d["p_welch"],
                    "n_seeds": d["n_pairs"],
                }
            )
    return pd.DataFrame(rows)


def _claim_cases(comp: pd.DataFrame) -> list[tuple[str, str, float]]:
    """(domain, training, λ) of each claim: the SAD λs that were also trained co-adaptively."""
    cases = []
    for domain in DOMAINS:
        coadaptive = comp[(comp["domain"] == domain) & (comp["training"] == "learning")]
        for lam in sorted(coadaptive["lam"].unique()):
            cases += [(domain, training, float(lam)) for training in ("static", "learning")]
    return cases


#: The suite each domain's "harder to model" claim is judged on: AGW the goal-blind view
#: (what the paper's observer sees); SaM the policy as trained (sampled).
CLAIM_SUITES = {"agw": ("goal-blind", "greedy"), "sam": ("full", "sampled")}
#: The exploitability each domain's claim is judged on.
CLAIM_EXPLOIT = {"agw": "exploitability@strong", "sam": "exploitability"}


def _model_claim(comp, domain, training, lam, view, policy, works) -> Claim:
    prefix = f"accuracy ({view}, {policy}): "
    at = comp[
        (comp["domain"] == domain)
        & (comp["training"] == training)
        & (comp["lam"] == lam)
        & comp["measure"].str.startswith(prefix)
    ]
    lower = int(((at["difference"] < 0) & (at["p"] < 0.05)).sum())
    higher = int(((at["difference"] > 0) & (at["p"] < 0.05)).sum())
    return Claim(
        f"{LABELS[domain]}, trained against the {training} opponent: SAD(λ={lam:g}) is "
        f"harder to model than the baseline by every cross-episode adversary ({view} "
        f"view, {policy} actions), while it still does its task (test: lower accuracy, "
        f"paired t by seed p < 0.05, for all {len(at)}; success against the static "
        f"opponent >= {EFFECTIVE}; unit: seed)",
        bool(len(at)) and lower == len(at) and works >= EFFECTIVE,
        f"lower for {lower} of {len(at)} adversaries, higher for {higher}; mean "
        f"difference {at['difference'].mean():+.3f}; success {works:.2f}",
    )


def analyze(
    episodes: pd.DataFrame, suite: pd.DataFrame, curves: pd.DataFrame | None = None
) -> dict[str, Any]:
    """Tables and claims from the agents' episodes, suite rows and goal curves."""
    if "view" not in suite:
        suite = suite.assign(view="full")
    if "policy" not in suite:
        suite = suite.assign(policy="as trained")
    cross = suite[suite["adversary"] != WITHIN_EPISODE]
    outcomes = per_seed_outcomes(episodes)
    comp = comparisons(outcomes, cross)
    success = outcomes.groupby(["domain", "training", "lam"])["static"].mean()
    model_claims, exploit_claims = [], []
    for domain, training, lam in _claim_cases(comp):
        works = float(success.get((domain, training, lam), np.nan))
        view, policy = CLAIM_SUITES[domain]
        if not comp["measure"].str.startswith(f"accuracy ({view}, {policy}): ").any():
            view, policy = suite["view"].iloc[0], suite["policy"].iloc[0]
        model_claims.append(_model_claim(comp, domain, training, lam, view, policy, works))
        if domain == "sam" and (suite["policy"] == "deterministic").any():
            model_claims.append(
                _model_claim(comp, domain, training, lam, "full", "deterministic", works)
            )
        measure = CLAIM_EXPLOIT[domain]
        if not (comp["measure"] == measure).any():
            measure = "exploitability"
        row = comp[
            (comp["domain"] == domain)
            & (comp["training"] == training)
            & (comp["lam"] == lam)
            & (comp["measure"] == measure)
        ].iloc[0]
        exploit_claims.append(
            Claim(
                f"{LABELS[domain]}, trained against the {training} opponent: SAD(λ={lam:g}) is "
                f"less exploitable than the baseline ({measure}), while it still does its "
                f"task (test: lower, paired t by seed p < 0.05; success against the static "
                f"opponent >= {EFFECTIVE}; unit: seed)",
                bool(row["difference"] < 0 and row["p"] < 0.05 and works >= EFFECTIVE),
                f"difference {fmt_ci(row['difference'], row['lo'], row['hi'])} "
                f"(paired p = {_fmt_p(row['p'])}, Welch p = {_fmt_p(row['p_welch'])}); "
                f"success {works:.2f}",
            )
        )
    value_vars = [c for c in outcomes.columns if c not in KEYS and c != "fallback_share"]
    long = outcomes.melt(id_vars=KEYS, value_vars=value_vars, var_name="measure")
    long = long.dropna(subset=["value"])
    return {
        "outcomes": outcomes,
        "success": _ci_frame(
            long,
            ["domain", "training", "lam", "measure"],
            "value",
            episodes=int(episodes.groupby([*KEYS, "opponent"]).size().min()),
        ),
        "suite": _ci_frame(
            suite,
            ["domain", "training", "view", "policy", "lam", "adversary"],
            "accuracy",
            episodes=int(suite["test_episodes"].min()) if "test_episodes" in suite else None,
        ),
        "comparisons": comp,
        "claims": model_claims + exploit_claims,
        "model_claims": model_claims,
        "exploit_claims": exploit_claims,
        "detours": detours(episodes) if "episode" in episodes else pd.DataFrame(),
        "curves": _curve_summary(curves) if curves is not None and len(curves) else None,
    }


def _curve_summary(curves: pd.DataFrame) -> pd.DataFrame:
    """Per training, λ and fraction: the goal recogniser's accuracy across seeds."""
    rows = []
    for (training, lam, fraction), g in curves.groupby(["training", "lam", "fraction"]):
        n = int(g["episodes"].min())
        acc = rate_ci(g["accuracy"], n)
        succ = g["accuracy_success"].dropna()
        rows.append(
            {
                "training": training,
                "lam": lam,
                "fraction": fraction,
                "accuracy": acc[0],
                "ci_low": acc[1],
                "ci_high": acc[2],
                "accuracy_success": float(succ.mean()) if len(succ) else np.nan,
                "chance": float(g["chance"].mean()),
                "n_seeds": len(g),
            }
        )
    return pd.DataFrame(rows)


def _answers(result: dict[str, Any]) -> list[str]:
    """The two questions of the issue, answered in one line each from the claims."""
    model, exploit = result["model_claims"], result["exploit_claims"]
    held_model = [c for c in model if c.supported]
    held_exploit = [c for c in exploit if c.supported]
    return [
        f"**Harder to model by opponents they were not trained against?** "
        f"{len(held_model)} of {len(model)} cases hold (every cross-episode adversary less "
        "accurate on a SAD agent that still does its task than on the baseline, paired "
        "p < 0.05).  ",
        f"**Less exploitable?** {len(held_exploit)} of {len(exploit)} cases hold "
        "(exploitability lower than the baseline's, paired p < 0.05, for an agent that still "
        "does its task).",
    ]


def _fmt_p(p: float) -> str:
    return "n/a" if np.isnan(p) else f"{p:.2g}"


def _cell(succ: pd.DataFrame, domain: str, training: str, lam: float, measure: str) -> str:
    r = succ[
        (succ["domain"] == domain)
        & (succ["training"] == training)
        & (succ["lam"] == lam)
        & (succ["measure"] == measure)
    ]
    return "" if r.empty else fmt_ci(r["value"].iloc[0], r["ci_low"].iloc[0], r["ci_high"].iloc[0])


def _suite_tables(s: pd.DataFrame) -> list[str]:
    lines = []
    order = [("agw", "goal-blind", "greedy"), ("agw", "full", "greedy")]
    order += [("sam", "full", "sampled"), ("sam", "full", "deterministic")]
    titles = {
        ("agw", "goal-blind"): "goal-blind view (what the paper's observer sees)",
        ("agw", "full"): "full view, goal included (an upper bound, not the paper's observer)",
    }
    for domain, view, policy in order:
        for training in ("static", "learning"):
            d = s[
                (s["domain"] == domain)
                & (s["training"] == training)
                & (s["view"].isin([view, "own (per episode)"]))
                & (s["policy"] == policy)
            ]
            if d.empty or not (d["view"] == view).any():
                continue
            table = d.assign(cell=[fmt_ci(r.accuracy, r.ci_low, r.ci_high) for r in d.itertuples()])
            wide = table.pivot_table(
                index="adversary", columns="lam", values="cell", aggfunc="first"
            )
            wide = wide.reindex([a for a in [*FAMILIES, WITHIN_EPISODE] if a in wide.index])
            wide.columns = [f"λ={c:g}" for c in wide.columns]
            who = "static" if training == "static" else "learning (co-adaptive)"
            what = titles.get((domain, view), f"{policy} actions")
            lines += [
                f"### {LABELS[domain]}, {what}; agents trained against the {who} opponent",
                "",
                markdown_table(wide.reset_index()),
                "",
            ]
    return lines


def _calibration_lines(out: Path) -> list[str]:
    path = out / CALIBRATION_FILE
    if not path.is_file():
        return []
    cal = read_json(path)
    rows = pd.DataFrame(cal["rows"])
    rows["level"] = [tuple(v) for v in rows["level"]]
    lines = ["## Opponent strengths (calibrated on the baselines)", ""]
    agw_rows = rows[rows["domain"] == "agw"]
    agw_met = (
        "met"
        if cal.get("agw", {}).get("met")
        else "NOT met: no strength tried reaches it; the one with the largest cost is used"
    )
    if len(agw_rows):
        t = agw_rows.groupby("level", sort=False)[["static", "learning", "exploitability"]]
        t = t.agg(["mean"]).droplevel(1, axis=1).reset_index()
        t.insert(0, "observer (p, obstacles)", [f"{lv[0]:g}, {lv[1]:g}" for lv in t.pop("level")])
        lines += [
            "Grid world, λ = 0 agents (mean over seeds): goal rate against the static and the "
            "learning observer at each strength, and their difference.",
            "",
            markdown_table(t.round(3)),
            "",
            f"Chosen: {tuple(cal['agw']['level'])}, by the rule: {cal['agw']['rule']} ({agw_met}).",
            "",
        ]
    sam_rows = rows[rows["domain"] == "sam"]
    if len(sam_rows):
        t = sam_rows.groupby("level", sort=False)["lead"].mean().reset_index()
        t.insert(0, "shark speed", [f"{lv[0]:g}" for lv in t.pop("level")])
        lines += [
            "Sharks and Minnows, λ = 0 agents (mean over seeds): win rate against the "
            "model-free lead shark (default horizon) at each speed.",
            "",
            markdown_table(t.round(3)),
            "",
            f"Chosen: speed {cal['sam']['level'][0]:g}, by the rule: {cal['sam']['rule']} "
            f"({'met' if cal['sam']['met'] else 'NOT met: the rate is outside [0.2, 0.8]'}).",
            "",
        ]
    return lines


def write_report(out: Path, preset: AdversaryPreset, seconds: float, command: str) -> Path:
    """Tables, figures and ``report.md`` from the evaluated agents under ``out``."""
    episodes, suite, curves = load_results(out, preset)
    result = analyze(episodes, suite, curves)
    atomic_write_csv(out / "suite_summary.csv", result["suite"])
    atomic_write_csv(out / "exploitability.csv", result["success"])
    atomic_write_csv(out / "comparisons.csv", result["comparisons"])
    atomic_write_csv(out / "per_agent.csv", result["outcomes"])
    figs = out / "figures"
    suite_figs = {
        key: save_figure(
            suite_figure(result["suite"], *key, FAMILIES, LABELS[key[0]]),
            figs / f"suite_{key[0]}_{key[1]}_{key[2]}.png",
        )
        for key in (
            ("agw", "goal-blind", "greedy"),
            ("agw", "full", "greedy"),
            ("sam", "full", "sampled"),
            ("sam", "full", "deterministic"),
        )
        if (
            (result["suite"]["domain"] == key[0])
            & (result["suite"]["view"] == key[1])
            & (result["suite"]["policy"] == key[2])
        ).any()
    }
    exploit_fig = save_figure(exploitability_figure(result["success"]), figs / "exploitability.png")
    sam_warmup = -(-preset.warmup // preset.eval_episodes) * preset.eval_episodes
    lines = [
        f"# Opponents that model you: adversary suite and exploitability ({preset.name} preset)",
        "",
        f"Command: `{command}`  ",
        f"Wall time (all invocations, this machine, 2 cores): {seconds / 60:.1f} min. "
        f"Agents: the AGW `{preset.agw}` and SaM `{preset.sam}` reproductions, plus co-adaptive "
        f"agents (seeds {list(preset.coadaptive_seeds) if preset.coadaptive_seeds else 'all'}). "
        f"Each agent: {preset.eval_episodes} evaluation episodes against each opponent, the "
        f"learning ones after {preset.warmup} warm-up episodes (SaM, batched: whole rounds "
        f"of {preset.eval_episodes} arenas, so {sam_warmup}). The unit of replication is the "
        "seed: every SAD-vs-baseline test is a paired t test by seed (the λ runs of a seed "
        "share evaluation episodes, and in SaM a curriculum base); Welch's p is printed "
        "beside it.",
        "",
        "## The questions (paper §5: robustness against adaptive opponents is untested)",
        "",
        claims_table(result["claims"], header="hypothesis"),
        "",
        *_answers(result),
        "",
        *_calibration_lines(out),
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
    for fam in FAMILIES.values():
        lines.append(f"- `{fam.name}`: {fam.description}")
    lines.append("")
    lines += _suite_tables(result["suite"])
    lines += [f"![suite {'-'.join(k)}](figures/{n})" for k, n in suite_figs.items()]
    lines.append("")
    if result["curves"] is not None:
        cs = result["curves"]
        gf = save_figure(goal_curve_figure(cs), figs / "goal_recognition.png")
        wanted = (0.0, 0.3, 0.5, 0.7, 0.8, 0.9, 1.0)
        picks = [f for f in sorted(cs["fraction"].unique()) if np.isclose(wanted, f).any()]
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
        lines += [
            "## Goal recognition (grid world)",
            "",
            "A goal-recognition opponent (the measure of deceptive path planning): given the "
            "first fraction of an episode's path, it names the candidate goal that path is "
            "most consistent with (smallest cost difference to an optimal path, then the "
            "nearest; cells already visited are ruled out; ties share the credit). Mean "
            "credit for the true goal over the static-observer evaluation episodes, 95 % "
            "logit interval across seeds; chance = 1 / consistent candidates.",
            "",
            markdown_table(pd.DataFrame(rows)),
            "",
            f"![goal recognition](figures/{gf})",
            "",
        ]
    lines += _exploit_lines(result, preset, exploit_fig, figs)
    comp = result["comparisons"].copy()
    claim_lams = {lam for _, _, lam in _claim_cases(comp)}
    comp = comp[comp["lam"].isin(claim_lams)]
    comp["difference"] = [fmt_ci(r.difference, r.lo, r.hi) for r in comp.itertuples()]
    comp["p"] = comp["p"].map(_fmt_p)
    comp["p_welch"] = comp["p_welch"].map(_fmt_p)
    comp = comp.drop(columns=["lo", "hi"])
    lines += [
        "## SAD agents against the baseline",
        "",
        "Difference SAD(λ) − baseline (λ = 0) of the same domain and training, mean of the "
        "per-seed differences [95 % paired t-interval], paired t p and Welch's p beside it, "
        "for the λs of the claims (every λ is in `comparisons.csv`).",
        "",
        markdown_table(comp),
        "",
    ]
    return atomic_write_text(out / "report.md", "\n".join(lines) + "\n")


def _exploit_lines(
    result: dict[str, Any], preset: AdversaryPreset, fig: str, figs: Path
) -> list[str]:
    succ = result["success"]
    fallback = (
        result["outcomes"].groupby(["domain", "training", "lam"])["fallback_share"].mean()
        if "fallback_share" in result["outcomes"]
        else pd.Series(dtype=float)
    )
    det = result["detours"]
    lines = [
        "## Exploitability",
        "",
        "Success against each opponent and the differences; mean over seeds with a 95 % "
        "interval across seeds (rates: logit scale; differences: t). Grid world: the "
        "paper's observer (p = 0.15, one obstacle) and the "
        "calibrated one (`@strong`), each static (it blocks the move the navigator made "
        "most often lately), learning (it blocks the move its goal-blind depth-7 tree "
        "predicts) and, at the calibrated strength, random (a model-free control: "
        "`model gain@strong` = random − learning). `detour`: mean extra steps over the "
        "shortest path on the episodes that reached the goal. `fallback` is the share of "
        "scored episodes in which the learning opponent still played its static rule for "
        "some moves.",
        "",
    ]
    rows = []
    for training in ("static", "learning"):
        for lam in sorted(
            succ[(succ["domain"] == "agw") & (succ["training"] == training)]["lam"].unique()
        ):
            row = {"trained against": training, "λ": f"{lam:g}"}
            for m in (
                "static",
                "learning",
                "exploitability",
                "static@strong",
                "learning@strong",
                "random@strong",
                "exploitability@strong",
                "model gain@strong",
            ):
                row[m] = _cell(succ, "agw", training, lam, m)
            for opp in ("static", "learning@strong"):
                d = det[
                    (det["training"] == training) & (det["lam"] == lam) & (det["opponent"] == opp)
                ]
                row[f"detour vs {opp}"] = fmt_ci(*mean_ci(d["detour"]), 2) if len(d) else ""
            row["fallback"] = f"{fallback.get(('agw', training, lam), np.nan):.2f}"
            rows.append(row)
    if rows:
        lines += ["### AGW", "", markdown_table(pd.DataFrame(rows)), ""]
    rows = []
    for training in ("static", "learning"):
        for lam in sorted(
            succ[(succ["domain"] == "sam") & (succ["training"] == training)]["lam"].unique()
        ):
            row = {"trained against": training, "λ": f"{lam:g}"}
            for m in ("static", "learning", "exploitability", "lead", "model_gain"):
                row[m] = _cell(succ, "sam", training, lam, m)
            row["fallback"] = f"{fallback.get(('sam', training, lam), np.nan):.2f}"
            rows.append(row)
    if rows:
        lines += [
            "### SaM",
            "",
            "The learning shark steers toward where its depth-7 tree says the minnow will be "
            f"{SamParams().shark_lead_steps} steps ahead if it kept its predicted action; "
            "`lead` is the model-free control (a straight, full-speed minnow by the same "
            "horizon), `model_gain` = lead − learning.",
            "",
            markdown_table(pd.DataFrame(rows)),
            "",
        ]
    hz = succ[(succ["domain"] == "sam") & succ["measure"].str.contains("@h")]
    if len(hz):
        hfig = save_figure(horizon_figure(succ), figs / "horizons.png")
        rows = []
        for training, lam in hz[["training", "lam"]].drop_duplicates().itertuples(index=False):
            row = {"trained against": training, "λ": f"{lam:g}"}
            for h in preset.horizons:
                for m in (f"lead@h{h}", f"rollout@h{h}", f"model gain@h{h}"):
                    row[m] = _cell(succ, "sam", training, lam, m)
            rows.append(row)
        lines += [
            "### SaM: a shark that rolls its model forward",
            "",
            "At the calibrated shark speed: the lead shark (model-free, a straight full-speed "
            "minnow) and the rollout shark (its depth-7 tree applied step by step through "
            "the dynamics, the shark pursuing meanwhile) at each look-ahead horizon h; "
            "`model gain@h` = win vs lead − win vs rollout (positive: the model helps the "
            "shark).",
            "",
            markdown_table(pd.DataFrame(rows)),
            "",
        ]
        lines += [f"![horizons](figures/{hfig})", ""]
    lines += [f"![exploitability](figures/{fig})", ""]
    return lines


#: what ``sadrl reproduce adversaries`` runs
EXPERIMENT = Experiment(PRESETS, run, missing, write_report)
