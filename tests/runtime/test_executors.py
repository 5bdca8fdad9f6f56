"""Executors run every task once and report failures per task."""

from __future__ import annotations

import pytest

from sadrl.errors import InvalidParameterError
from sadrl.runtime.executors import LocalExecutor, SerialExecutor, make_executor


def square_or_fail(x: int) -> int:
    if x == 3:
        raise ValueError("three is not allowed")
    return x * x


@pytest.mark.parametrize("executor", [SerialExecutor(), LocalExecutor(2)])
def test_every_item_once_with_errors_reported(executor):
    results = dict(executor.map_unordered(square_or_fail, range(5)))
    assert sorted(results) == [0, 1, 2, 3, 4]
    assert {k: v.result for k, v in results.items() if v.ok} == {0: 0, 1: 1, 2: 4, 4: 16}
    assert not results[3].ok and "three is not allowed" in results[3].error


def test_make_executor():
    assert isinstance(make_executor(1), SerialExecutor)
    assert isinstance(make_executor(2), LocalExecutor)
    with pytest.raises(InvalidParameterError):
        LocalExecutor(-1)


def write_pid_and_sleep(path: str) -> int:
    import os
    import time

    with open(path, "w") as handle:
        handle.write(str(os.getpid()))
    time.sleep(120)
    return 0


def test_workers_exit_when_their_parent_is_killed(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    pidfile = tmp_path / "worker.pid"
    script = (
        f"import sys; sys.path.insert(0, {os.path.dirname(__file__)!r})\n"
        "from test_executors import write_pid_and_sleep\n"
        "from sadrl.runtime.executors import LocalExecutor\n"
        f"for _ in LocalExecutor(2).map_unordered(write_pid_and_sleep, [{str(pidfile)!r}]): pass\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", script])
    deadline = time.time() + 60
    while not (pidfile.is_file() and pidfile.read_text()) and time.time() < deadline:
        time.sleep(0.1)
    worker = int(pidfile.read_text())
    parent.send_signal(signal.SIGKILL)
    parent.wait()
    deadline = time.time() + 15
    while time.time() < deadline:
        try:
            os.kill(worker, 0)
        except ProcessLookupError:
            break
        time.sleep(0.2)
    else:
        os.kill(worker, signal.SIGKILL)
        pytest.fail("the worker outlived its parent")


def test_worker_counts_are_validated():
    for bad in (0, -1, True, 1.5):
        with pytest.raises(InvalidParameterError):
            make_executor(bad)


def test_an_entry_point_runs_one_thread_in_every_pool():
    """init_process (every entry point and worker calls it) leaves one thread in each
    BLAS and OpenMP pool already loaded and in torch: two BLAS threads beside a busy core
    made the MLP opponent's fit 8x slower."""
    import torch
    from threadpoolctl import threadpool_info

    from sadrl.runtime.executors import init_process

    init_process()
    pools = threadpool_info()
    assert any(p["user_api"] == "blas" for p in pools)
    assert all(p["num_threads"] == 1 for p in pools), pools
    assert torch.get_num_threads() == 1


def test_cluster_executor_options_are_checked_by_name_before_anything_is_written(
    tmp_path, monkeypatch
):
    pytest.importorskip("submitit")
    monkeypatch.chdir(tmp_path)  # where the slurm executor's log folder would go
    for bad, message in [
        ({"slurm_acount": "a"}, "'slurm_acount'"),
        ({"partitio": "cpu"}, "known: cluster, detach, folder"),
        ({"timeout_min": 5}, "sets timeout_min itself"),
    ]:
        with pytest.raises(InvalidParameterError, match=message):
            make_executor(1, "slurm", bad)
    assert list(tmp_path.iterdir()) == []
    # submitit's own names, shared or per cluster kind, pass
    good = {"cluster": "local", "slurm_account": "a", "local_setup": [], "name": "x"}
    assert make_executor(1, "slurm", good).folder == tmp_path / "sadrl-slurm"


def test_ray_options_are_checked_against_ray_init():
    pytest.importorskip("ray")
    with pytest.raises(InvalidParameterError, match=r"'num_cpuz'.*known: address, "):
        make_executor(1, "ray", {"num_cpuz": 2})
