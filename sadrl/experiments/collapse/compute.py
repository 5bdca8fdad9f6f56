"""What the collapse study runs: every agent trained, evaluated with its pairs recorded
and put through the goal-blind opponent suite, then the scripted navigators."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

from sadrl.errors import RunFailedError
from sadrl.experiments.agw import REFERENCE_FILE, reference_episodes
from sadrl.experiments.collapse.presets import (
    SUITE_FILE,
    VARIANTS,
    VIEWS,
    VariantsPreset,
    variant_config,
)
from sadrl.judging.suite import judge_evaluation
from sadrl.runtime.evaluation import EVAL_FILE, load_run_model
from sadrl.runtime.executors import Executor
from sadrl.runtime.storage import atomic_write_csv, atomic_write_parquet
from sadrl.training.config import TrainConfig
from sadrl.training.run import is_finished_run, run_name, train

__all__ = ["AgentTask", "agent_task", "missing", "run", "tasks"]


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
    refs = [] if (out / REFERENCE_FILE).is_file() else [REFERENCE_FILE]
    return [n for n, d in zip(names, done, strict=True) if not d] + refs


def run(out: Path, preset: VariantsPreset, *, executor: Executor, progress: bool = True) -> int:
    """Train, evaluate and run the suite for every agent; play the scripted references."""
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
    if not (out / REFERENCE_FILE).is_file():
        atomic_write_parquet(out / REFERENCE_FILE, reference_episodes(preset.reference_episodes))
    return len(todo)
