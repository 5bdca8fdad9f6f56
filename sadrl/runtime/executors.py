"""Executors: where a sweep's tasks run. Local worker processes by default.

An executor only maps a picklable function over picklable items and yields each
``(item, outcome)`` as it finishes; it knows nothing about training. Executors are found
by name in the ``sadrl.runtime.executors`` entry-point group (``local``, ``slurm``, ``ray``
ship with sadrl); a package adds one by declaring a class there whose constructor
takes ``workers`` and keyword options (``--executor-opt``) and that implements
:class:`Executor`.
"""

from __future__ import annotations

import multiprocessing
import os
import traceback
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from typing import Any, Generic, Protocol, TypeVar

from sadrl.errors import InvalidParameterError

__all__ = [
    "ENTRY_POINT_GROUP",
    "Executor",
    "LocalExecutor",
    "Outcome",
    "SerialExecutor",
    "available_executors",
    "check_workers",
    "init_process",
    "make_executor",
    "remote_call",
]

T = TypeVar("T")
R = TypeVar("R")


@dataclass(frozen=True)
class Outcome(Generic[R]):
    """A task's result, or the error it raised (as text: it crossed a process boundary)."""

    result: R | None = None
    error: str | None = None

    @property
    def ok(self) -> bool:
        """True when the task finished without raising."""
        return self.error is None


def _call(fn: Callable[[T], R], item: T) -> Outcome[R]:
    try:
        return Outcome(result=fn(item))
    except Exception as err:  # reported per task; the sweep goes on with the others
        return Outcome(error=f"{type(err).__name__}: {err}\n{traceback.format_exc()}")


def remote_call(fn: Callable[[T], R], item: T) -> Outcome[R]:
    """What a worker of another engine (a cluster job, a Ray task) runs: the process-wide
    set-up of a sadrl worker, then ``fn(item)`` as an :class:`Outcome`."""
    init_process()
    return _call(fn, item)


def _exit_with_parent(parent: int, every: float = 1.0) -> None:
    """Poll until this worker's parent process is gone, then exit at once.

    A worker whose parent was killed would otherwise finish its task and block for
    ever writing the result to a pipe nobody reads.
    """
    import threading
    import time

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(every)
        os._exit(1)

    threading.Thread(target=watch, name="sadrl-parent-watch", daemon=True).start()


def _init_pool_worker(parent: int) -> None:
    init_process()
    _exit_with_parent(parent)


def init_process() -> None:
    """The process-wide set-up of an entry point (the CLI, every executor's worker): one
    OpenMP, BLAS and torch thread, and matplotlib's file-only Agg backend. Library
    functions leave these alone."""
    # One OpenMP thread per worker (scikit-learn's gradient boosting): two workers that
    # each spin two OpenMP threads on two cores ran a 2 s fit for over 10 minutes.
    os.environ["OMP_NUM_THREADS"] = "1"
    # one torch thread per process: two were never faster here, and 3x slower when busy
    import torch

    torch.set_num_threads(1)
    # One BLAS thread as well, in every library already loaded: numpy's and scipy's
    # OpenBLAS start a thread per core at import (the variable above comes too late for
    # them), and the MLP opponent's fit ran 8x slower on two of them beside a busy core
    # (8.0 s against 1.1 s, the same weights bit for bit).
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1)
    import matplotlib

    matplotlib.use("Agg")


class Executor(Protocol):
    """Runs ``fn`` on each item and yields ``(item, Outcome)`` in completion order."""

    def map_unordered(
        self, fn: Callable[[T], R], items: Iterable[T]
    ) -> Iterator[tuple[T, Outcome[R]]]: ...


class SerialExecutor:
    """Runs every task in this process, one after another (tests, debugging)."""

    def map_unordered(
        self, fn: Callable[[T], R], items: Iterable[T]
    ) -> Iterator[tuple[T, Outcome[R]]]:
        """Yield each item's outcome as soon as it is computed."""
        init_process()
        for item in items:
            yield item, _call(fn, item)


class LocalExecutor:
    """A pool of local worker processes (spawned, one torch thread each)."""

    def __init__(self, workers: int | None = None) -> None:
        self.workers = check_workers(workers)

    def map_unordered(
        self, fn: Callable[[T], R], items: Iterable[T]
    ) -> Iterator[tuple[T, Outcome[R]]]:
        """Submit all items and yield each outcome as its worker finishes."""
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(
            self.workers,
            mp_context=context,
            initializer=_init_pool_worker,
            initargs=(os.getpid(),),
        ) as pool:
            pending: dict[Future[Outcome[R]], T] = {pool.submit(_call, fn, it): it for it in items}
            try:
                while pending:
                    done, _ = wait(pending, return_when=FIRST_COMPLETED)
                    for future in done:
                        yield pending.pop(future), future.result()
            except BaseException:
                for future in pending:
                    future.cancel()
                raise


def check_workers(workers: int | None) -> int:
    """The number of worker processes: ``workers`` (an int >= 1), or all cores for None."""
    if workers is None:
        return os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidParameterError(f"workers must be an integer >= 1, got {workers!r}")
    return workers


ENTRY_POINT_GROUP = "sadrl.executors"
#: The executors sadrl ships (also declared as entry points in its package metadata, so
#: they are found when sadrl runs from a source tree that was not installed).
BUILTIN_EXECUTORS: dict[str, str] = {
    "local": "sadrl.runtime.executors:LocalExecutor",
    "slurm": "sadrl.runtime.slurm:SlurmExecutor",
    "ray": "sadrl.runtime.ray:RayExecutor",
}


def available_executors() -> dict[str, str]:
    """Executor name -> ``module:class``: sadrl's own and every installed plug-in's."""
    from importlib.metadata import entry_points

    found = dict(BUILTIN_EXECUTORS)
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        found[ep.name] = ep.value
    return found


def _load(target: str) -> Any:
    import importlib

    module, _, attr = target.partition(":")
    return getattr(importlib.import_module(module), attr)


def make_executor(
    workers: int | None = None, name: str = "local", options: dict[str, Any] | None = None
) -> Any:
    """The executor called ``name`` with ``workers`` and keyword ``options``.

    ``local`` (the default): a :class:`SerialExecutor` for one worker, else a
    :class:`LocalExecutor` (default: all cores). Any other name is looked up in
    :func:`available_executors` and built as ``cls(workers, **options)``.
    """
    options = dict(options or {})
    if name == "local":
        if options:
            raise InvalidParameterError(
                f"the local executor takes no options, got {sorted(options)}"
            )
        workers = check_workers(workers)
        return SerialExecutor() if workers == 1 else LocalExecutor(workers)
    known = available_executors()
    if name not in known:
        raise InvalidParameterError(
            f"unknown executor {name!r}; choose one of {', '.join(sorted(known))}"
        )
    if workers is not None:
        check_workers(workers)
    try:
        return _load(known[name])(workers, **options)
    except TypeError as err:
        raise InvalidParameterError(f"the {name} executor rejected its options: {err}") from None
