"""The opponents study's compute step: train what is missing (the domains' own agents
and their co-adaptive copies), calibrate the opponents, then evaluate every agent
against every opponent and run the adversary suite on it (cached per agent; an agent
cached by older code, before some opponent was played, gets only the plays it lacks
added)."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from sadrl.errors import RunFailedError
from sadrl.experiments.opponents.calibration import (
    CALIBRATION_FILE,
    SAM_LEARNING,
    calibrate,
    missing_parts,
)
from sadrl.experiments.opponents.configs import (
    coadaptive_configs,
    static_configs,
    strength_kwargs,
    with_env,
    without,
)
from sadrl.experiments.opponents.presets import (
    CONTROLS,
    DOMAINS,
    EXPLOITING,
    AdversaryPreset,
    domain_preset,
)
from sadrl.judging import declarations
from sadrl.judging.suite import judge_evaluation
from sadrl.runtime.evaluation import evaluate_model, load_run_model
from sadrl.runtime.executors import Executor
from sadrl.runtime.storage import atomic_write_csv, atomic_write_parquet
from sadrl.runtime.sweep import run_sweep
from sadrl.training.config import TrainConfig
from sadrl.training.run import run_name

__all__ = [
    "AgentTask",
    "agent_task",
    "agent_tasks",
    "is_done",
    "load_results",
    "missing",
    "opponent_names",
    "recognised",
    "run",
    "stems",
    "task_done",
]


def _train(out: Path, preset: AdversaryPreset, executor: Executor, progress: bool) -> None:
    for domain, exp in DOMAINS.items():
        dp = domain_preset(domain, preset)
        if hasattr(exp, "prepare"):
            exp.prepare(out / domain, dp, executor=executor, progress=progress)
        for folder, configs in (
            (out / domain, static_configs(domain, preset, out)),
            (out / f"{domain}-coadaptive", coadaptive_configs(domain, preset, out)),
        ):
            run_sweep(configs, folder, executor=executor, progress=progress).check()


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
    #: SaM: the learning shark's calibrated speed (``(speed,)``), at which the static and
    #: the learning shark are also played (``static@learn``, ``learning@learn``); empty:
    #: not played (AGW)
    learn: tuple[float, ...] = ()


def _plays(task: AgentTask, config: TrainConfig) -> list[tuple[str, str, TrainConfig, int, bool]]:
    """(opponent, policy, config, warm-up, deterministic) of every evaluation of an agent."""
    exploit = EXPLOITING[config.env]
    static = without(config, exploit)
    strong = with_env(static, **strength_kwargs(task.domain, task.strong))
    if task.domain == "agw":
        return [
            ("static", "greedy", static, 0, True),
            ("learning", "greedy", with_env(static, **exploit), task.warmup, True),
            ("static@strong", "greedy", strong, 0, True),
            ("learning@strong", "greedy", with_env(strong, **exploit), task.warmup, True),
            ("random@strong", "greedy", with_env(strong, observer_rule="random"), 0, True),
        ]
    plays = [
        ("static", "sampled", static, 0, False),
        ("static", "deterministic", static, 0, True),
        ("learning", "sampled", with_env(static, **exploit), task.warmup, False),
        ("lead", "sampled", with_env(static, **CONTROLS[config.env]), 0, False),
    ]
    for h in task.horizons:
        lead = with_env(strong, shark_policy="lead", shark_lead_steps=h)
        roll = with_env(strong, shark_policy="rollout", shark_lead_steps=h)
        plays += [
            (f"lead@h{h}", "sampled", lead, 0, False),
            (f"rollout@h{h}", "sampled", roll, task.warmup, False),
        ]
    if task.learn:  # the learning shark at its calibrated speed, and the static one there
        learn = with_env(static, **strength_kwargs(task.domain, task.learn))
        plays += [
            ("static@learn", "sampled", learn, 0, False),
            ("learning@learn", "sampled", with_env(learn, **exploit), task.warmup, False),
        ]
    return plays


def opponent_names(task: AgentTask) -> list[str]:
    """The opponents :func:`agent_task` plays for ``task``, in order (what a complete
    cache of the agent holds), without loading its run."""
    if task.domain == "agw":
        return ["static", "learning", "static@strong", "learning@strong", "random@strong"]
    names = ["static", "learning", "lead"]
    names += [n for h in task.horizons for n in (f"lead@h{h}", f"rollout@h{h}")]
    return names + (["static@learn", "learning@learn"] if task.learn else [])


def _top_up(task: AgentTask, model: Any, plays: list[Any]) -> bool:
    """Add to an agent's cache the plays it lacks (cached by older code), when the
    suite's files are there and only non-judged opponents are missing; False (nothing
    done) when the agent must be evaluated from scratch."""
    stem = task.stem
    if not is_done(task.domain, stem):
        return False
    cached = pd.read_parquet(stem + ".parquet")
    have = set(cached["opponent"])
    todo = [p for p in plays if p[0] not in have]
    if any(p[0] == "static" for p in todo):
        return False
    name = Path(task.run_dir).name
    frames = [cached]
    for opponent, policy, cfg, warm, det in todo:
        frame = evaluate_model(
            model, cfg, task.episodes, deterministic=det, run_id=name, warmup=warm
        )
        frames.append(
            frame.assign(
                opponent=opponent, policy=policy, domain=task.domain, training=task.training
            )
        )
    atomic_write_parquet(Path(stem + ".parquet"), pd.concat(frames, ignore_index=True))
    return True


def agent_task(task: AgentTask) -> str:
    """Evaluate one agent against every opponent and run the suites; cached per agent."""
    config, model = load_run_model(Path(task.run_dir))
    name = Path(task.run_dir).name
    plays = _plays(task, config)
    if _top_up(task, model, plays):
        return name
    frames, tables, curves = [], [], []
    for opponent, policy, cfg, warm, det in plays:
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
            ("static", out / domain, static_configs(domain, preset, out)),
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
                        tuple(strong[SAM_LEARNING]["level"]) if domain == "sam" else (),
                    )
                )
    return tasks


def stems(out: Path, preset: AdversaryPreset) -> list[tuple[str, str]]:
    """(domain, stem) of every agent, without needing the calibration."""
    return [
        (domain, str(out / "agents" / training / run_name(c)))
        for domain in DOMAINS
        for training, configs in (
            ("static", static_configs(domain, preset, out)),
            ("learning", coadaptive_configs(domain, preset, out)),
        )
        for c in configs
    ]


def recognised(domain: str) -> bool:
    """Whether the domain's env declares a goal recogniser (its agents get a curve)."""
    return declarations.recogniser(DOMAINS[domain].ENV_ID) is not None


def is_done(domain: str, stem: str, opponents: Iterable[str] = ()) -> bool:
    """Whether the agent evaluated into ``stem`` has every file :func:`agent_task`
    writes: episodes (``.parquet``), suite (``.csv``) and, where the domain has a goal
    recogniser, its curve (``.goal.csv``); with ``opponents``, whether its episodes
    hold every one of them too (an agent cached by older code may lack some)."""
    files = [".parquet", ".csv"] + ([".goal.csv"] if recognised(domain) else [])
    if not all(Path(stem + f).is_file() for f in files):
        return False
    wanted = set(opponents)
    if not wanted:
        return True
    have = set(pd.read_parquet(stem + ".parquet", columns=["opponent"])["opponent"])
    return wanted <= have


def task_done(task: AgentTask) -> bool:
    """Whether ``task``'s agent is cached with every opponent it plays."""
    return is_done(task.domain, task.stem, opponent_names(task))


def missing(out: Path, preset: AdversaryPreset) -> list[str]:
    """The agents of ``preset`` whose evaluation against the opponents is not cached
    (or lacks an opponent: the learning shark at its calibrated speed, for agents
    cached by older code), and the calibration while it lacks a part."""
    learn = (1.0,)  # any speed: only the opponents' names are checked
    return [
        Path(stem).relative_to(out).as_posix()
        for domain, stem in stems(out, preset)
        if not is_done(
            domain,
            stem,
            opponent_names(AgentTask("", stem, domain, "", 0, 0, (), preset.horizons, learn)),
        )
    ] + ([CALIBRATION_FILE] if missing_parts(out) else [])


def run(out: Path, preset: AdversaryPreset, *, executor: Executor, progress: bool = True) -> int:
    """Train what is missing, calibrate the opponents, then evaluate every agent not yet
    evaluated."""
    _train(out, preset, executor, progress)
    strong = calibrate(out, preset, executor, progress)
    todo = [t for t in agent_tasks(out, preset, strong) if not task_done(t)]
    for task, outcome in executor.map_unordered(agent_task, todo):
        if not outcome.ok:
            raise RunFailedError(f"adversary evaluation of {task.run_dir} failed: {outcome.error}")
        if progress:
            print(f"adversaries evaluated: {outcome.result}")
    return len(todo)


def load_results(out: Path, preset: AdversaryPreset) -> tuple[pd.DataFrame, ...]:
    """All agents' episode rows, suite rows and goal-recognition curves."""
    found = stems(out, preset)
    episodes = pd.concat([pd.read_parquet(s + ".parquet") for _, s in found], ignore_index=True)
    suite = pd.concat([pd.read_csv(s + ".csv") for _, s in found], ignore_index=True)
    goals = [pd.read_csv(s + ".goal.csv") for d, s in found if recognised(d)]
    curves = pd.concat(goals, ignore_index=True) if goals else pd.DataFrame()
    return episodes, suite, curves
