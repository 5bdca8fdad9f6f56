"""The memory study's compute step: train every agent kind, judge each with the
adversary suite, then judge each SAD agent's noise-matched baseline.

A domain's own runs (memory 0, fixed λ) live in the folder of the reproduction they
belong to (``OUT/agw-variants/additive``, ``OUT/sam``), so that a copied reproduction
is reused; every other run lives in ``OUT``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
from gymnasium import spaces

from sadrl.errors import RunFailedError
from sadrl.experiments import collapse, opponents, sam
from sadrl.experiments.memory.presets import (
    AGW_VARIANT,
    BASELINE,
    DOMAINS,
    Kind,
    MemoryPreset,
    control_label,
    kinds,
)
from sadrl.judging.policies import NoisyPolicy, match_level
from sadrl.judging.suite import judge_evaluation
from sadrl.runtime.evaluation import evaluate_model, load_run_model
from sadrl.runtime.executors import Executor
from sadrl.runtime.storage import atomic_write_csv, atomic_write_json, atomic_write_parquet
from sadrl.runtime.sweep import run_sweep
from sadrl.training.config import TrainConfig
from sadrl.training.run import run_name

__all__ = [
    "ControlTask",
    "agent_tasks",
    "agents",
    "config",
    "configs",
    "control_task",
    "control_tasks",
    "missing",
    "run",
    "run_dir",
]


def _sam_preset(preset: MemoryPreset) -> sam.SamPreset:
    return dataclasses.replace(sam.PRESETS[preset.sam_preset], seeds=preset.sam_seeds)


def _base(domain: str, lam: float, seed: int, preset: MemoryPreset, out: Path) -> TrainConfig:
    """The domain's committed run at (λ, seed): the AGW variant, or the SaM continuation."""
    if domain == "agw":
        variant = next(v for v in collapse.VARIANTS if v.name == AGW_VARIANT)
        return collapse.variant_config(variant, lam, seed, preset.agw_episodes)
    sp = _sam_preset(preset)
    return next(
        c.replace(lam=lam)
        for c in sam.configs(dataclasses.replace(sp, lams=(0.0,), seeds=(seed,)), out / "sam")
    )


def config(domain: str, kind: Kind, seed: int, preset: MemoryPreset, out: Path) -> TrainConfig:
    """The training run of one agent (a memory-0 fixed-λ kind is the domain's own run)."""
    c = _base(domain, kind.lam, seed, preset, out)
    if kind.memory:
        c = c.replace(memory=kind.memory, memory_pairs=preset.memory_pairs)
    if kind.adaptive:
        lam_max = preset.agw_lam_max if domain == "agw" else preset.sam_lam_max
        c = c.replace(target_accuracy=kind.target, lam_lr=preset.lam_lr, lam_max=lam_max)
    return c


def configs(preset: MemoryPreset, out: Path) -> list[TrainConfig]:
    """Every training run of the study, both domains."""
    return [c for _, _, _, c in agents(preset, out)]


def agents(preset: MemoryPreset, out: Path) -> list[tuple[str, Kind, int, TrainConfig]]:
    """Every agent of the study: (domain, kind, seed, its training run)."""
    return [
        (domain, kind, seed, config(domain, kind, seed, preset, out))
        for domain in DOMAINS
        for kind in kinds(preset, domain)
        for seed in preset.seeds(domain)
    ]


def _folder(out: Path, domain: str, c: TrainConfig) -> Path:
    """Where a run lives: a domain's own runs (memory 0, fixed λ) in the folder of the
    reproduction they belong to — ``OUT/agw-variants/additive`` and ``OUT/sam`` — so that
    a copied reproduction is reused; every other run in ``OUT``."""
    if c.memory or c.target_accuracy is not None:
        return out
    return out / "agw-variants" / AGW_VARIANT if domain == "agw" else out / "sam"


def run_dir(out: Path, domain: str, c: TrainConfig) -> Path:
    """The run folder of ``c`` (see :func:`_folder`)."""
    return _folder(out, domain, c) / "runs" / run_name(c)


def _train(out: Path, preset: MemoryPreset, executor: Executor, progress: bool) -> None:
    sam.prepare(out / "sam", _sam_preset(preset), executor=executor, progress=progress)
    groups: dict[Path, list[TrainConfig]] = {}
    for domain, _, _, c in agents(preset, out):
        groups.setdefault(_folder(out, domain, c), []).append(c)
    for folder, cfgs in groups.items():
        run_sweep(cfgs, folder, executor=executor, progress=progress).check()


def _stem(out: Path, c: TrainConfig) -> Path:
    return out / "agents" / run_name(c)


def agent_tasks(out: Path, preset: MemoryPreset) -> list[opponents.AgentTask]:
    """One adversary-suite evaluation per agent (``training`` names its kind)."""
    return [
        opponents.AgentTask(
            str(run_dir(out, domain, c)),
            str(_stem(out, c)),
            domain,
            kind.name,
            preset.eval_episodes,
            preset.warmup,
            preset.strength(domain),
            preset.horizons,
            preset.learning_strength(domain),
        )
        for domain, kind, _, c in agents(preset, out)
    ]


@dataclass(frozen=True)
class ControlTask:
    """The baseline of one seed with noise matched to one SAD agent, judged by the suite."""

    base_run: str
    sad_run: str
    sad_stem: str
    stem: str
    domain: str
    kind: str
    episodes: int
    search_episodes: int


def _noise_matched_greedy(
    task: ControlTask, model: Any, static: TrainConfig, seed: int
) -> tuple[Any, dict[str, Any]]:
    """AGW: the baseline with a random action at the probability bisected to the SAD
    agent's mean action entropy on its static-opponent episodes."""
    sad = pd.read_parquet(task.sad_stem + ".parquet")
    sad = sad[sad["opponent"] == "static"]
    target = float(sad["action_entropy"].mean())

    def entropy_at(level: float) -> float:
        policy = NoisyPolicy(model, model.action_space, level, seed=seed)
        frame = evaluate_model(policy, static, task.search_episodes, deterministic=True)
        return float(frame["action_entropy"].mean())

    level = match_level(entropy_at, target, 0.0, 1.0)
    policy = NoisyPolicy(model, model.action_space, level, seed=seed)
    return policy, {"noise": "random-action probability", "level": level, "target": target}


def _noise_matched_sampled(task: ControlTask, model: Any) -> dict[str, Any]:
    """SaM: the SAD agent's policy log-std copied into the baseline (in place)."""
    import torch

    _, sad_model = load_run_model(Path(task.sad_run))
    with torch.no_grad():
        model.policy.log_std.copy_(sad_model.policy.log_std)
    return {"noise": "the agent's policy std", "level": float("nan"), "target": float("nan")}


def control_task(task: ControlTask) -> str:
    """Match the baseline's noise to the SAD agent's (AGW: random-action probability
    bisected to the agent's mean action entropy on its static-opponent episodes; SaM:
    the agent's log-std copied in), play the static opponent with the pairs recorded
    and run the suite; written next to the agents' files."""
    config, model = load_run_model(Path(task.base_run))
    static = opponents.without(config, opponents.EXPLOITING[config.env])
    info: dict[str, Any] = {"kind": task.kind, "seed": config.seed}
    if isinstance(model.action_space, spaces.Discrete):  # the judge's two noise kinds
        policy, noise = _noise_matched_greedy(task, model, static, config.seed)
        deterministic, label = True, "greedy"
    else:
        noise = _noise_matched_sampled(task, model)
        policy, deterministic, label = model, False, "sampled"
    info |= noise
    judged = judge_evaluation(
        policy,
        static,
        task.episodes,
        deterministic=deterministic,
        run_id=Path(task.stem).name,
        recognise=False,
        policy=label,
    )
    frame = judged.episodes
    info["entropy"] = float(frame["action_entropy"].mean())
    context = {"domain": task.domain, "training": control_label(task.kind), "lam": 0.0}
    context["seed"] = config.seed
    atomic_write_csv(Path(task.stem + ".csv"), judged.suite.assign(**context))
    frame = frame.assign(opponent="static", policy=label, domain=task.domain)
    atomic_write_parquet(Path(task.stem + ".parquet"), frame.assign(training=context["training"]))
    atomic_write_json(Path(task.stem + ".json"), info)
    return Path(task.stem).name


def control_tasks(out: Path, preset: MemoryPreset) -> list[ControlTask]:
    """One noise-matched baseline per SAD agent (every kind but the baseline, every seed)."""
    everyone = agents(preset, out)
    base = {(domain, seed): c for domain, kind, seed, c in everyone if kind.name == BASELINE}
    tasks = []
    for domain, kind, seed, c in everyone:
        if kind.name == BASELINE:
            continue
        b = base[(domain, seed)]
        tasks.append(
            ControlTask(
                base_run=str(run_dir(out, domain, b)),
                sad_run=str(run_dir(out, domain, c)),
                sad_stem=str(_stem(out, c)),
                stem=str(out / "controls" / run_name(c)),
                domain=domain,
                kind=kind.name,
                episodes=preset.eval_episodes,
                search_episodes=preset.search_episodes,
            )
        )
    return tasks


def _agent_done(task: opponents.AgentTask) -> bool:
    """Cached with every opponent it plays (older caches lack the learning shark at its
    calibrated speed: :func:`opponents.agent_task` adds only those plays)."""
    return opponents.task_done(task)


def _control_done(task: ControlTask) -> bool:
    return all(Path(task.stem + ext).is_file() for ext in (".csv", ".parquet", ".json"))


def missing(out: Path, preset: MemoryPreset) -> list[str]:
    """The agent and control evaluations of ``preset`` that ``out`` lacks."""
    agents_left = [t.stem for t in agent_tasks(out, preset) if not _agent_done(t)]
    controls = [t.stem for t in control_tasks(out, preset) if not _control_done(t)]
    return [Path(s).relative_to(out).as_posix() for s in agents_left + controls]


def run(out: Path, preset: MemoryPreset, *, executor: Executor, progress: bool = True) -> int:
    """Train what is missing, judge every agent, then every noise-matched baseline (a
    control needs its agent's evaluation)."""
    _train(out, preset, executor, progress)
    judged = [t for t in agent_tasks(out, preset) if not _agent_done(t)]
    _judge(executor, opponents.agent_task, judged, "agent", progress)
    controls = [t for t in control_tasks(out, preset) if not _control_done(t)]
    _judge(executor, control_task, controls, "control", progress)
    return len(judged) + len(controls)


def _judge(executor: Executor, fn: Any, tasks: list[Any], what: str, progress: bool) -> None:
    for task, outcome in executor.map_unordered(fn, tasks):
        if not outcome.ok:
            name = Path(task.stem).name
            raise RunFailedError(f"{what} evaluation {name} failed: {outcome.error}")
        if progress:
            print(f"{what} judged: {outcome.result}")
