"""The Slurm (submitit's local cluster: real subprocesses) and Ray (a local Ray) executors
pass the local pool's executor tests, run a sweep, and survive a killed worker."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from sadrl.errors import Detached, InvalidParameterError
from sadrl.runtime.executors import available_executors, make_executor
from sadrl.runtime.sweep import run_sweep
from sadrl.training import TrainConfig

TINY = TrainConfig.from_flat(
    env="sadrl/AdversarialGridWorld-v0",
    algo="dqn",
    timesteps=300,
    algo_kwargs={"learning_starts": 50, "buffer_size": 1000},
)


def square_or_fail(x: int) -> int:
    if x == 3:
        raise ValueError("three is not allowed")
    return x * x


def die_once(marker: str) -> str:
    """Kill this worker process the first time (no marker yet), succeed the next."""
    path = Path(marker)
    if not path.exists():
        path.write_text(str(os.getpid()))
        os.kill(os.getpid(), signal.SIGKILL)
    return "survived"


def thread_setup(_: int) -> tuple[str | None, int]:
    import torch

    return os.environ.get("OMP_NUM_THREADS"), torch.get_num_threads()


@pytest.fixture(scope="module")
def importable_tests():
    """Workers are new processes: they find this module's task functions through
    PYTHONPATH (sadrl's own tasks are found as the installed package)."""
    here = str(Path(__file__).parent)
    old = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = here if not old else f"{here}{os.pathsep}{old}"
    yield
    if old is None:
        del os.environ["PYTHONPATH"]
    else:
        os.environ["PYTHONPATH"] = old


@pytest.fixture(scope="module")
def ray_executor(importable_tests):
    ray = pytest.importorskip("ray")
    executor = make_executor(2, "ray", {"max_retries": 1})
    yield executor
    ray.shutdown()


@pytest.fixture
def slurm_executor(tmp_path, importable_tests):
    pytest.importorskip("submitit")
    return make_executor(2, "slurm", {"cluster": "local", "folder": str(tmp_path / "jobs")})


@pytest.fixture(params=["slurm", "ray"])
def executor(request):
    return request.getfixturevalue(f"{request.param}_executor")


def test_both_are_found_by_name():
    assert {"local", "slurm", "ray"} <= set(available_executors())
    with pytest.raises(InvalidParameterError, match="unknown executor"):
        make_executor(2, "dask")
    with pytest.raises(InvalidParameterError, match="no options"):
        make_executor(2, "local", {"partition": "gpu"})


def test_every_item_once_with_errors_reported(executor):
    results = dict(executor.map_unordered(square_or_fail, range(5)))
    assert sorted(results) == [0, 1, 2, 3, 4]
    assert {k: v.result for k, v in results.items() if v.ok} == {0: 0, 1: 1, 2: 4, 4: 16}
    assert not results[3].ok and "three is not allowed" in results[3].error


def test_workers_get_one_thread(executor):
    (_, outcome), *_ = executor.map_unordered(thread_setup, [0])
    assert outcome.result == ("1", 1)


def test_a_sweep_completes_then_skips_everything(executor, tmp_path):
    configs = [TINY.replace(seed=s) for s in (0, 1)]
    first = run_sweep(configs, tmp_path / "out", executor=executor, progress=False)
    assert len(first.completed) == 2 and not first.failed
    again = run_sweep(configs, tmp_path / "out", executor=executor, progress=False)
    assert len(again.skipped) == 2 and not again.completed


def test_a_killed_worker_is_a_failure_or_a_retry_and_a_rerun_completes(executor, tmp_path):
    marker = str(tmp_path / "died")
    (_, first), *_ = executor.map_unordered(die_once, [marker])
    assert Path(marker).is_file()  # the first attempt was killed
    if first.ok:  # Ray: retried once in a new worker
        assert first.result == "survived"
    else:  # Slurm: the job ended without a result; the re-run completes
        assert "without a result" in first.error
        (_, second), *_ = executor.map_unordered(die_once, [marker])
        assert second.ok and second.result == "survived"


def test_detach_submits_and_returns(tmp_path, importable_tests):
    pytest.importorskip("submitit")
    detached = make_executor(
        2, "slurm", {"cluster": "local", "folder": str(tmp_path / "jobs"), "detach": True}
    )
    with pytest.raises(Detached, match="submitted 2 task"):
        list(detached.map_unordered(square_or_fail, [1, 2]))
