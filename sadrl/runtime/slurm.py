"""A Slurm executor through submitit (``pip install sadrl[slurm]``): one job-array task
per item, with the array's parallelism capped.

Each task runs in a fresh process on a cluster node, set up as every sadrl worker is
(:func:`~sadrl.runtime.executors.init_process`). Outcomes are collected as the jobs finish; a
job that dies (killed, out of time or memory) comes back as a failed outcome, and the
sweep that submitted it rebuilds the run when it is run again. With ``detach=True``
the executor submits and returns at once (:class:`~sadrl.errors.Detached`): the jobs
outlive the driver and write their run folders themselves, and running the same
command again finds what finished and submits what is missing -- except items whose
recorded job (``sadrl-jobs.json`` in the executor's folder, item key -> job id) is still
queued or running (``squeue``; for submitit's local cluster, the job's process alive).
"""

from __future__ import annotations

import getpass
import hashlib
import json
import math
import os
import pickle
import subprocess
import time as clock
import warnings
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any, NoReturn, TypeVar

from sadrl.errors import Detached, InvalidParameterError
from sadrl.runtime.executors import Outcome, remote_call
from sadrl.runtime.storage import atomic_write_json

__all__ = ["JOBS_FILE", "QueueWarning", "SlurmExecutor", "active_jobs", "item_key"]

#: The detached submissions' record in the executor's folder: ``{"jobs": {key: job id}}``.
JOBS_FILE = "sadrl-jobs.json"


class QueueWarning(UserWarning):
    """The queue could not be read: every missing item is submitted again."""


def item_key(item: Any) -> str:
    """What identifies ``item`` across invocations: its ``key`` attribute when it has one
    (a sweep's task: its run folder and evaluation), else a hash of its pickle."""
    key = getattr(item, "key", None)
    if isinstance(key, str):
        return key
    return "sha256:" + hashlib.sha256(pickle.dumps(item)).hexdigest()


def _slurm_queue() -> set[str]:
    """The ids of this user's jobs Slurm still holds (pending, running, completing...),
    array tasks one by one (``squeue --array``: ``12345_7``)."""
    result = subprocess.run(
        ["squeue", "--noheader", "--array", "--user", getpass.getuser(), "--format=%i"],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    return {line.strip() for line in result.stdout.splitlines() if line.strip()}


def _first(ids: list[str]) -> str:
    """The first three ids, and an ellipsis for the rest."""
    return ", ".join(ids[:3]) + (", ..." if len(ids) > 3 else "")


def _alive(job_id: str) -> bool:
    """A submitit local job (its id is its process id) whose process still runs."""
    try:
        os.kill(int(job_id), 0)
    except (ValueError, ProcessLookupError):
        return False
    except PermissionError:
        return True
    return True


def active_jobs(cluster: str, ids: Iterable[str]) -> set[str] | None:
    """Which of the job ``ids`` are still queued or running on ``cluster`` (Slurm: by
    ``squeue``; submitit's local cluster: by process), or None when the queue cannot be
    read (``squeue`` missing or failing)."""
    ids = set(ids)
    if not ids:
        return set()
    if cluster != "slurm":
        return {i for i in ids if _alive(i)}
    try:
        queued = _slurm_queue()
    except (OSError, subprocess.SubprocessError):
        return None
    return ids & queued


T = TypeVar("T")
R = TypeVar("R")


class SlurmExecutor:
    """Run each item as one task of a Slurm job array (submitit's ``AutoExecutor``).

    ``folder`` holds submitit's logs and pickles (default ``sadrl-slurm`` in the working
    directory); ``cluster`` is submitit's (None: Slurm when ``sbatch`` is found, else
    local processes; ``"local"`` runs real subprocesses, as the tests do); ``workers``
    caps how many array tasks run at once; ``time`` (minutes), ``mem_gb`` and
    ``partition`` go to Slurm, and any other keyword to ``update_parameters`` as
    submitit names it (e.g. ``slurm_account``).
    """

    def __init__(
        self,
        workers: int | None = None,
        *,
        folder: str = "sadrl-slurm",
        cluster: str | None = None,
        time: float = 60.0,
        mem_gb: float = 4.0,
        partition: str | None = None,
        detach: bool = False,
        poll: float = 1.0,
        **parameters: Any,
    ) -> None:
        try:
            import submitit
        except ImportError:
            raise InvalidParameterError(
                "the slurm executor needs submitit: pip install 'sadrl[slurm]'"
            ) from None
        _check_parameter_names(parameters)  # before submitit makes its folder
        if workers is not None and (isinstance(workers, bool) or int(workers) != workers):
            raise InvalidParameterError(f"workers must be an integer >= 1, got {workers!r}")
        if workers is not None and workers < 1:
            raise InvalidParameterError(f"workers must be an integer >= 1, got {workers!r}")
        if not isinstance(detach, bool):
            raise InvalidParameterError(f"detach must be true or false, got {detach!r}")
        self.folder = Path(folder).absolute()
        self.detach = detach
        self.poll = float(poll)
        self.workers = workers
        try:
            self._executor = submitit.AutoExecutor(folder=str(self.folder), cluster=cluster)
        except ValueError as err:
            raise InvalidParameterError(f"submitit rejected the cluster: {err}") from None
        params: dict[str, Any] = {"timeout_min": math.ceil(time), "cpus_per_task": 1}
        if self._executor.cluster == "slurm":
            params |= {"mem_gb": math.ceil(mem_gb), "slurm_array_parallelism": workers or 256}
            if partition:
                params["slurm_partition"] = partition
        try:
            self._executor.update_parameters(**params, **parameters)
        except (TypeError, ValueError, AssertionError, NameError) as err:
            first = str(err).splitlines()[0] if str(err) else type(err).__name__
            raise InvalidParameterError(
                f"submitit rejected the executor options: {first}"
            ) from None

    def map_unordered(
        self, fn: Callable[[T], R], items: Iterable[T]
    ) -> Iterator[tuple[T, Outcome[R]]]:
        """Submit every item as one array task; yield each outcome as its job ends."""
        items = list(items)
        if not items:
            return
        if self._executor.cluster != "slurm" and not self.detach:
            # submitit's local processes: nothing caps them, so keep ``workers`` running
            cap = self.workers or len(items)
            yield from self._collect(
                items, lambda k: self._executor.submit(remote_call, fn, items[k]), cap
            )
            return
        if self.detach:
            self._detach(fn, items)
        jobs = self._executor.map_array(remote_call, [fn] * len(items), items)
        yield from self._collect(items, jobs.__getitem__, len(items))

    def _recorded(self) -> dict[str, str]:
        """The detached submissions recorded in :data:`JOBS_FILE` (none if unreadable)."""
        try:
            data = json.loads((self.folder / JOBS_FILE).read_text(encoding="utf-8"))
            jobs = data["jobs"]
        except (OSError, ValueError, KeyError, TypeError):
            return {}
        if not isinstance(jobs, dict):
            return {}
        return {str(k): str(v) for k, v in jobs.items()}

    def _detach(self, fn: Callable[[T], R], items: list[T]) -> NoReturn:
        """Submit the items whose recorded job is no longer queued or running, record the
        new jobs, and raise :class:`Detached` saying what was submitted and skipped."""
        recorded = self._recorded()
        keys = [item_key(item) for item in items]
        active = active_jobs(self._executor.cluster, recorded.values())
        if active is None:
            warnings.warn(
                "squeue could not be read: every run not finished is submitted again (a "
                "duplicate of a queued one finds it claimed or finished and stops)",
                QueueWarning,
                stacklevel=4,
            )
            active = set()
        waiting = {k: recorded[k] for k in keys if recorded.get(k) in active}
        todo = [item for item, k in zip(items, keys, strict=True) if k not in waiting]
        jobs = self._executor.map_array(remote_call, [fn] * len(todo), todo) if todo else []
        kept = {k: v for k, v in recorded.items() if v in active}
        new = {item_key(item): job.job_id for item, job in zip(todo, jobs, strict=True)}
        atomic_write_json(self.folder / JOBS_FILE, {"jobs": kept | new})
        note = f"submitted {len(jobs)} task(s)"
        if jobs:
            note += f" (jobs {_first([j.job_id for j in jobs])})"
        if waiting:
            note += (
                f"; {len(waiting)} still queued or running (jobs "
                f"{_first(sorted(set(waiting.values())))}), not submitted again"
            )
        raise Detached(
            f"{note}; logs in {self.folder}. Run the same command again to collect what "
            "finished and submit what is missing"
        )

    def _collect(
        self, items: list[T], submit: Callable[[int], Any], cap: int
    ) -> Iterator[tuple[T, Outcome[R]]]:
        """Yield each item's outcome as its job ends, with at most ``cap`` jobs pending:
        ``submit(k)`` starts (or, for a submitted array, returns) item k's job. The jobs
        still pending are cancelled when the caller stops."""
        queue = list(range(len(items)))
        pending: dict[int, Any] = {}
        try:
            while queue or pending:
                while queue and len(pending) < cap:
                    k = queue.pop(0)
                    pending[k] = submit(k)
                finished = [k for k, job in pending.items() if job.done()]
                for k in finished:
                    yield items[k], _outcome(pending.pop(k))
                if pending and not finished:
                    clock.sleep(self.poll)
        except BaseException:
            for job in pending.values():
                job.cancel(check=False)
            raise


#: The options the executor takes itself (the others go to submitit).
OWN_OPTIONS = ("cluster", "detach", "folder", "mem_gb", "partition", "poll", "time")
#: submitit's shared parameters that the executor sets itself (from ``time`` and one CPU).
_SET_HERE = ("cpus_per_task", "timeout_min")


def _submitit_names() -> tuple[set[str], dict[str, set[str]]] | None:
    """submitit's shared parameter names and, per cluster kind, its own (passed as
    ``<kind>_<name>``), read from submitit 1.5 (the names are private there: None when
    they cannot be read, and submitit's own check is left to refuse unknown names)."""
    try:
        from submitit import AutoExecutor
        from submitit.core import plugins

        shared = set(AutoExecutor._valid_parameters())
        return shared, {k: set(v._valid_parameters()) for k, v in plugins.get_executors().items()}
    except (ImportError, AttributeError, TypeError):
        return None


def _check_parameter_names(parameters: dict[str, Any]) -> None:
    """Refuse option names that neither the executor nor submitit takes, in one line that
    lists the known ones (an unknown name otherwise stops submitit with a NameError)."""
    names = _submitit_names()
    if names is None:
        return
    shared, kinds = names

    def known(name: str) -> bool:
        kind, _, rest = name.partition("_")
        return name in shared or rest in kinds.get(kind, ())

    mine = sorted(k for k in parameters if k in _SET_HERE)
    if mine:
        raise InvalidParameterError(
            f"the slurm executor sets {', '.join(mine)} itself: give time (minutes) instead; "
            "each task has one CPU"
        )
    unknown = sorted(k for k in parameters if not known(k))
    if unknown:
        shown = sorted({*OWN_OPTIONS, *shared} - set(_SET_HERE))
        raise InvalidParameterError(
            f"the slurm executor does not know the option(s) {', '.join(map(repr, unknown))}; "
            f"known: {', '.join(shown)}, and slurm_<name> for any of submitit's Slurm "
            "parameters (e.g. slurm_account, slurm_qos)"
        )


def _outcome(job: Any) -> Outcome[Any]:
    """A finished job's outcome; a job that died without a result is a failed outcome."""
    try:
        return job.result()
    except Exception as err:  # the job was killed, timed out, or its process crashed
        return Outcome(
            error=f"{type(err).__name__}: job {job.job_id} ended without a result: {err}"
        )
