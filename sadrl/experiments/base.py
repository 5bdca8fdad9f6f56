"""Experiment: what ``sadrl reproduce`` and ``sadrl report`` need of an experiment.

Compute, then analyse, then render: :attr:`Experiment.run` trains and evaluates
everything (and caches what the report needs), :attr:`Experiment.write_report` only
reads what was computed. :func:`sweep_experiment` builds the compute side of an
experiment that is one sweep (with an optional step before and after it).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sadrl.runtime.executors import Executor, LocalExecutor, SerialExecutor
from sadrl.runtime.sweep import RunTask, check_sweep, run_sweep
from sadrl.training.config import TrainConfig
from sadrl.training.run import run_name

__all__ = ["Experiment", "sweep_experiment"]

#: ``run(out, preset, *, executor, progress)`` -> runs completed by this call
Run = Callable[..., int]
#: ``write_report(out, preset, seconds, command)`` -> the report's path
WriteReport = Callable[[Path, Any, float, str], Path]
#: ``missing(out, preset)`` -> what ``out`` still lacks, by name
Missing = Callable[[Path, Any], list[str]]
#: a step before or after the sweep: ``hook(out, preset, *, executor, progress)``
Hook = Callable[..., None]


@dataclass(frozen=True)
class Experiment:
    """An experiment's presets, its compute step, what is missing, and its report."""

    presets: Mapping[str, Any]
    run: Run
    missing: Missing
    write_report: WriteReport


def sweep_experiment(
    presets: Mapping[str, Any],
    configs: Callable[[Any, Path], list[TrainConfig]],
    write_report: WriteReport,
    *,
    prepare: Hook | None = None,
    finish: Hook | None = None,
    eval_checkpoints: bool = False,
    deterministic: bool = True,
) -> Experiment:
    """An experiment that is one sweep of ``configs(preset, out)`` into ``out/runs``, each
    run evaluated on ``preset.eval_episodes`` episodes; ``prepare`` runs before it (e.g.
    a curriculum base per seed; the sweep's configs are checked before it, so that a bad
    one fails before anything is built) and ``finish`` after it (e.g. controls)."""

    def run(out: Path, preset: Any, *, executor: Executor, progress: bool = True) -> int:
        if prepare is not None:
            # every run's config first: a bad one is an error before the step builds anything
            local = isinstance(executor, (SerialExecutor, LocalExecutor))
            check_sweep(configs(preset, out), device=local)
            prepare(out, preset, executor=executor, progress=progress)
        result = run_sweep(
            configs(preset, out),
            out,
            eval_episodes=preset.eval_episodes,
            eval_checkpoints=eval_checkpoints,
            deterministic=deterministic,
            executor=executor,
            progress=progress,
        )
        result.check()
        if finish is not None:
            finish(out, preset, executor=executor, progress=progress)
        return len(result.completed)

    def missing(out: Path, preset: Any) -> list[str]:
        tasks = [
            RunTask(c, out / "runs" / run_name(c), preset.eval_episodes)
            for c in configs(preset, out)
        ]
        return [t.run_dir.name for t in tasks if not t.is_done()]

    return Experiment(presets, run, missing, write_report)
