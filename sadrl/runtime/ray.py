"""A Ray executor (``pip install sadrl[ray]``): one Ray core task per item.

Each task asks for one CPU and runs in a Ray worker set up as every sadrl worker is
(:func:`~sadrl.runtime.executors.init_process`, ``OMP_NUM_THREADS=1``). Results stream back as
they finish (``ray.wait``); the tasks still pending are cancelled when the driver stops.
A task is retried only when its worker process dies (``max_retries``); an exception in
a task is a failed outcome, never retried.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from typing import Any, TypeVar

from sadrl.errors import InvalidParameterError
from sadrl.runtime.executors import Outcome, remote_call

__all__ = ["RayExecutor"]

T = TypeVar("T")
R = TypeVar("R")


class RayExecutor:
    """Run each item as a ``ray.remote(num_cpus=1)`` task.

    ``address`` is the cluster to join (None: a local Ray with ``workers`` CPUs, started
    here without the dashboard, or the one this process already joined); ``max_retries``
    is how often a task whose worker died is run again.
    """

    def __init__(
        self,
        workers: int | None = None,
        *,
        address: str | None = None,
        max_retries: int = 1,
        **init_kwargs: Any,
    ) -> None:
        try:
            import ray
        except ImportError:
            raise InvalidParameterError(
                "the ray executor needs ray: pip install 'sadrl[ray]'"
            ) from None
        _check_option_names(init_kwargs, ray.init)
        if isinstance(max_retries, bool) or not isinstance(max_retries, int) or max_retries < 0:
            raise InvalidParameterError(f"max_retries must be an integer >= 0, got {max_retries!r}")
        self._ray = ray
        if not ray.is_initialized():
            options: dict[str, Any] = {
                "address": address,
                "include_dashboard": False,
                "log_to_driver": False,
                "runtime_env": {"env_vars": {"OMP_NUM_THREADS": "1"}},
            }
            if address is None and workers is not None:
                options["num_cpus"] = int(workers)
            try:
                ray.init(**options, **init_kwargs)
            except (TypeError, ValueError, ConnectionError, RuntimeError) as err:
                raise InvalidParameterError(f"ray.init failed: {err}") from None
        self._task = ray.remote(num_cpus=1, max_retries=max_retries)(remote_call)

    def map_unordered(
        self, fn: Callable[[T], R], items: Iterable[T]
    ) -> Iterator[tuple[T, Outcome[R]]]:
        """Submit every item; yield each outcome as soon as its task ends."""
        ray = self._ray
        pending = {self._task.remote(fn, item): item for item in items}
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    yield pending.pop(ref), _outcome(ray, ref)
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)


#: The options the executor takes itself; any other goes to ``ray.init``.
OWN_OPTIONS = ("address", "max_retries")


def _check_option_names(init_kwargs: dict[str, Any], init: Callable[..., Any]) -> None:
    """Refuse option names that neither the executor nor ``ray.init`` takes, listing those
    it knows (from ``ray.init``'s signature); names with a leading underscore are
    ``ray.init``'s private ones and are left to it."""
    import inspect

    named = [
        p.name
        for p in inspect.signature(init).parameters.values()
        if p.kind is not inspect.Parameter.VAR_KEYWORD
    ]
    known = sorted({*OWN_OPTIONS, *named})
    unknown = sorted(k for k in init_kwargs if k not in known and not k.startswith("_"))
    if unknown:
        raise InvalidParameterError(
            f"the ray executor does not know the option(s) {', '.join(map(repr, unknown))}; "
            f"known: {', '.join(known)}"
        )


def _outcome(ray: Any, ref: Any) -> Outcome[Any]:
    """A finished task's outcome; a task whose worker died past its retries is a failure."""
    try:
        return ray.get(ref)
    except ray.exceptions.RayError as err:
        return Outcome(error=f"{type(err).__name__}: the task ended without a result: {err}")
