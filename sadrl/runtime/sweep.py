"""Sweeps: a grid of run configs trained (and evaluated) by an executor, resumably.

Each task is one run folder under ``<out>/runs/``. A run folder only appears,
complete, when its training ends (see :func:`sadrl.training.train`), and its
evaluation file is written atomically, so a sweep that is killed and started again
skips what is finished and redoes only what was cut short.

Several sweeps, on one host or on many sharing a file system, may work on one ``out``:
each run is claimed while it is built (see :mod:`sadrl.runtime.storage`), a run another process
holds or finished first is reported as done elsewhere (``elsewhere``, or ``skipped``
when nothing is left to do), never as a failure, and a run killed part-way (e.g. by a
wall-time limit) is rebuilt from scratch by the next sweep once its claim is stale.
Every path handed to a worker is absolute (the run folders and a config's
``init_model``), so a worker with another working directory (a cluster job, another
host) reads and writes where the sweep meant.

Nothing stale is passed off as new: a finished run is one whose files read back whole
(a damaged one is built again, with a warning); an evaluation made with other settings
(episodes, sampled or mode actions, checkpoints) is made again, the training kept; and
finished runs made by another sadrl version or git commit are reused with a warning, or
refused with ``strict_provenance`` (:mod:`sadrl.runtime.provenance`).
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import shutil
import time
import warnings
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from sadrl.errors import InvalidParameterError, OutputError, RunClaimedError, RunFailedError
from sadrl.runtime.evaluation import EVAL_FILE, evaluate_run
from sadrl.runtime.executors import Executor, LocalExecutor, SerialExecutor, make_executor
from sadrl.runtime.layout import (
    DamagedRunWarning,
    eval_is_current,
    is_damaged_run,
    run_file_problems,
)
from sadrl.runtime.provenance import check_provenance, strict_default
from sadrl.runtime.storage import claim_owner, claimed
from sadrl.training.config import TrainConfig
from sadrl.training.factory import check_config
from sadrl.training.run import (
    check_same_config,
    check_tensorboard_root,
    is_finished_run,
    run_name,
    train,
)

__all__ = [
    "ELSEWHERE",
    "RunTask",
    "SweepResult",
    "check_sweep",
    "clear_dead_claim",
    "discard_damaged_run",
    "grid",
    "run_sweep",
    "run_task",
]


@dataclass(frozen=True)
class RunTask:
    """One run of a sweep: its config, its folder and the evaluation that follows.

    ``eval_checkpoints`` and ``deterministic`` left None are, to :meth:`is_done`, whatever
    the evaluation found was made with, and to :func:`run_task`, the defaults (the final
    model, mode actions): a check of which runs are missing need not know them.
    """

    config: TrainConfig
    run_dir: Path
    eval_episodes: int = 0
    eval_checkpoints: bool | None = None
    deterministic: bool | None = None
    #: write SB3's TensorBoard events live to ``tensorboard/<run name>/`` (None: none)
    tensorboard: str | None = None

    def __post_init__(self) -> None:
        # absolute, not resolved: a symlinked mount point keeps the name every host knows
        object.__setattr__(self, "run_dir", Path(self.run_dir).absolute())

    @property
    def key(self) -> str:
        """What identifies this task across invocations (the Slurm executor's record of
        queued jobs): its run folder and evaluation settings."""
        parts = [str(self.run_dir), self.eval_episodes, self.eval_checkpoints, self.deterministic]
        return json.dumps(parts)

    def is_done(self) -> bool:
        """True when training and (if asked) evaluation are both finished, the evaluation
        with this task's settings."""
        if not is_finished_run(self.run_dir):
            return False
        return self.eval_episodes == 0 or self.eval_is_current()

    def eval_is_current(self) -> bool:
        """True when the run's evaluation reads back and was made with this task's settings."""
        return eval_is_current(
            self.run_dir,
            self.eval_episodes,
            deterministic=self.deterministic,
            checkpoints=self.eval_checkpoints,
        )


@dataclass
class SweepResult:
    """What a sweep did: runs found finished, runs completed now, runs another live
    process is building (``elsewhere``), and failures."""

    skipped: list[str] = field(default_factory=list)
    completed: list[str] = field(default_factory=list)
    elsewhere: list[str] = field(default_factory=list)
    failed: dict[str, str] = field(default_factory=dict)
    seconds: float = 0.0

    def check(self) -> None:
        """Raise :class:`RunFailedError` if a run failed, :class:`RunClaimedError` if
        another process is still building some (what a pipeline that needs every run
        finished does after its sweep)."""
        if self.failed:
            first = next(iter(self.failed.values())).splitlines()[0]
            raise RunFailedError(f"{len(self.failed)} run(s) failed, e.g. {first}")
        if self.elsewhere:
            raise RunClaimedError(
                f"{len(self.elsewhere)} run(s) are being built by another process; run "
                "this command again when it is done"
            )


def grid(base: TrainConfig, lams: Sequence[float], seeds: Sequence[int]) -> list[TrainConfig]:
    """Every (λ, seed) combination of ``base``, λ-major."""
    return [base.replace(lam=float(lam), seed=int(seed)) for lam in lams for seed in seeds]


def check_sweep(
    configs: Sequence[TrainConfig],
    *,
    device: bool = True,
    tensorboard: Path | str | None = None,
) -> None:
    """Refuse a sweep before it writes anything: a run listed twice (the sweep would
    find itself building it "elsewhere"), a TensorBoard folder that cannot be made, and
    any config that :func:`~sadrl.training.train` would refuse
    (:func:`~sadrl.training.factory.check_config`; ``device`` when the runs start on
    this machine), so that a bad input is one error now rather than a failed run each.
    Configs that differ only in λ and seed share one env check (neither changes it)."""
    names = Counter(run_name(c) for c in configs)
    twice = [name for name, count in names.items() if count > 1]
    if twice:
        raise InvalidParameterError(
            f"the sweep lists {len(twice)} run(s) more than once (e.g. {twice[0]}); give "
            "each config once"
        )
    check_tensorboard_root(tensorboard)
    checked: set[str] = set()
    for config in configs:
        key = json.dumps(
            {k: v for k, v in config.to_dict().items() if k not in ("lam", "seed")},
            sort_keys=True,
            default=str,
        )
        if key not in checked:
            check_config(config, device=device)
            checked.add(key)


#: run_task's result for a run another live process is building ("done elsewhere")
ELSEWHERE = "elsewhere"
#: run_task's result for a run another process finished (and evaluated) meanwhile
FOUND = "found"


def clear_dead_claim(path: Path) -> None:
    """Remove the claim that a builder killed after finishing ``path`` (between moving it
    into place and releasing its claim) left behind: take it over and release it. A live
    holder is left alone; it is releasing the claim itself."""
    if claim_owner(path) is None:
        return
    with contextlib.suppress(RunClaimedError), claimed(path):
        pass


def discard_damaged_run(path: Path) -> None:
    """Remove the damaged run folder ``path`` (:func:`~sadrl.runtime.layout.is_damaged_run`)
    under its claim, so that it can be built again: renamed to a temporary folder first
    (which the next builder removes if this process dies meanwhile), then deleted. A run
    another live process holds is left to it (:class:`RunClaimedError`)."""
    with claimed(path):
        if not is_damaged_run(path):  # rebuilt or discarded by another process meanwhile
            return
        aside = path.parent / f".{path.name}.tmp-damaged-{os.getpid()}-{secrets.token_hex(4)}"
        try:
            os.replace(path, aside)
        except OSError as err:
            raise OutputError(
                f"cannot move the damaged {path} aside: {err.strerror or err}"
            ) from None
        shutil.rmtree(aside, ignore_errors=True)


def _absolute_paths(config: TrainConfig) -> TrainConfig:
    """``config`` with ``init_model`` made absolute against this process's working
    directory: a worker with another one (a cluster job, another host) would not find a
    relative path. Its run name is unchanged whenever the path has a folder part (names
    use the path's last two parts)."""
    if config.init_model is None or Path(config.init_model).is_absolute():
        return config
    return config.replace(init_model=str(Path(config.init_model).absolute()))


def _evaluate(task: RunTask) -> None:
    evaluate_run(
        task.run_dir,
        task.eval_episodes,
        deterministic=task.deterministic is not False,
        checkpoints=bool(task.eval_checkpoints),
    )


def run_task(task: RunTask) -> str:
    """Train the run if its folder is missing (or damaged), then evaluate it if asked and
    its evaluation is missing or was made with other settings.

    Returns ``"done"``, :data:`ELSEWHERE` when another live process holds the run's
    claim (it trains and evaluates it), or :data:`FOUND` when another process finished
    everything meanwhile (nothing left to do here; counted as skipped). Losing the race
    to a duplicate -- the folder appeared finished while this process trained, or its
    claim was taken over -- is one of these two, never a failure. A finished run made
    with other settings is a :class:`~sadrl.errors.ConfigMismatchError`.
    """
    did = False
    if is_finished_run(task.run_dir):
        check_same_config(task.run_dir, task.config)
        clear_dead_claim(task.run_dir)
    else:
        did = True
        try:
            if is_damaged_run(task.run_dir):
                discard_damaged_run(task.run_dir)
            train(task.config, task.run_dir, tensorboard=task.tensorboard)
        except OutputError as err:  # RunClaimedError included
            if is_finished_run(task.run_dir):  # lost the race: another process finished it
                check_same_config(task.run_dir, task.config)
                return FOUND if task.is_done() else ELSEWHERE  # the finisher evaluates it
            if isinstance(err, RunClaimedError):
                return ELSEWHERE  # a live process holds the claim: it builds the run
            raise
    if not task.eval_episodes or task.eval_is_current():
        if (task.run_dir / EVAL_FILE).is_file():
            clear_dead_claim(task.run_dir / EVAL_FILE)
        return "done" if did else FOUND
    # claimed, so that a run finished by one sweep is evaluated by one sweep only
    try:
        with claimed(task.run_dir / EVAL_FILE):
            if task.eval_is_current():
                return FOUND if not did else "done"  # evaluated elsewhere meanwhile
            _evaluate(task)
    except RunClaimedError:
        return ELSEWHERE
    return "done"


def _warn_damaged(run_dirs: Sequence[Path]) -> None:
    """One line for the damaged run folders a sweep is about to build again."""
    if run_dirs:
        first = run_dirs[0]
        warnings.warn(
            f"{len(run_dirs)} run folder(s) under {first.parent} do not read back whole and "
            f"are built again (e.g. {first.name}: {'; '.join(run_file_problems(first))})",
            DamagedRunWarning,
            stacklevel=3,
        )


def run_sweep(
    configs: Sequence[TrainConfig],
    out: Path | str,
    *,
    eval_episodes: int = 0,
    eval_checkpoints: bool = False,
    deterministic: bool = True,
    executor: Executor | None = None,
    workers: int | None = None,
    progress: bool = True,
    tensorboard: Path | str | None = None,
    strict_provenance: bool | None = None,
) -> SweepResult:
    """Run every config into ``<out>/runs/<run name>/``, skipping finished runs.

    ``out`` is made absolute (against this process's working directory) before any task
    is handed to the executor; run names and the configs recorded are unchanged. The
    configs are checked (:func:`check_sweep`) before anything is written; the device
    only for a local executor (a cluster's workers may have devices this host lacks:
    each run checks it where it starts).
    Finished runs made by other code are reused with a
    :class:`~sadrl.runtime.provenance.ProvenanceWarning`, or with ``strict_provenance``
    refused before any work (a :class:`~sadrl.runtime.provenance.ProvenanceMismatchError`;
    None: as :func:`~sadrl.runtime.provenance.provenance_policy` says, else False).
    Damaged run folders (files that do not read back) are built again, with a warning.
    """
    strict = strict_default() if strict_provenance is None else bool(strict_provenance)
    executor = executor or make_executor(workers)  # bad worker counts fail before any write
    if not configs:
        raise InvalidParameterError("the sweep has no runs (empty λ or seed list)")
    local = isinstance(executor, (SerialExecutor, LocalExecutor))
    check_sweep(configs, device=local, tensorboard=tensorboard)
    runs = Path(out).absolute() / "runs"
    try:
        runs.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(f"cannot write to {runs}: {err.strerror or err}") from None
    tasks = [
        RunTask(
            _absolute_paths(c),  # a worker elsewhere (a cluster job) reads them as meant
            runs / run_name(c),  # the name of the config as given (it names by path tail)
            eval_episodes,
            eval_checkpoints,
            deterministic,
            None if tensorboard is None else str(Path(tensorboard).absolute()),
        )
        for c in configs
    ]
    check_provenance([t.run_dir for t in tasks if is_finished_run(t.run_dir)], strict=strict)
    _warn_damaged([t.run_dir for t in tasks if is_damaged_run(t.run_dir)])
    done = [t for t in tasks if t.is_done()]
    for t in done:  # resuming: a finished run must have been made with the same settings
        check_same_config(t.run_dir, t.config)
        clear_dead_claim(t.run_dir)
        clear_dead_claim(t.run_dir / EVAL_FILE)
    result = SweepResult(skipped=[t.run_dir.name for t in done])
    todo = [t for t in tasks if not t.is_done()]
    start = time.perf_counter()
    columns = (
        TextColumn("sweep"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("{task.description}"),
    )
    with Progress(*columns, disable=not progress, transient=False) as bar:
        job = bar.add_task("", total=len(tasks), completed=len(result.skipped))
        for task, outcome in executor.map_unordered(run_task, todo):
            name = task.run_dir.name
            if outcome.ok and outcome.result == ELSEWHERE:
                result.elsewhere.append(name)
            elif outcome.ok and outcome.result == FOUND:
                result.skipped.append(name)
            elif outcome.ok:
                result.completed.append(name)
            else:
                result.failed[name] = outcome.error or "failed"
            bar.update(job, advance=1, description=name)
    result.seconds = time.perf_counter() - start
    return result
