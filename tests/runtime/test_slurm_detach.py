"""Detached Slurm re-runs skip the runs whose recorded jobs are still queued (submitit
and ``squeue`` mocked: no cluster needed)."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from types import SimpleNamespace

import pytest

pytest.importorskip("submitit")

from sadrl.errors import Detached
from sadrl.runtime import slurm
from sadrl.runtime.executors import make_executor
from sadrl.runtime.sweep import RunTask
from sadrl.training import TrainConfig


class FakeSubmitit:
    """submitit's AutoExecutor on a Slurm cluster: array jobs numbered ``<n>_<k>``."""

    cluster = "slurm"

    def __init__(self) -> None:
        self.arrays: list[list] = []

    def map_array(self, fn, fns, items):
        self.arrays.append(list(items))
        n = 100 + len(self.arrays)
        return [SimpleNamespace(job_id=f"{n}_{k}") for k in range(len(items))]


@pytest.fixture
def executor(tmp_path, monkeypatch):
    detached = make_executor(
        2, "slurm", {"cluster": "local", "folder": str(tmp_path / "jobs"), "detach": True}
    )
    monkeypatch.setattr(detached, "_executor", FakeSubmitit())
    return detached


def _submit(executor, items) -> str:
    with pytest.raises(Detached) as note:
        list(executor.map_unordered(str, items))
    return str(note.value)


def test_a_rerun_submits_only_what_is_not_queued(executor, monkeypatch):
    queue = {"101_0", "101_2"}  # the first array's tasks 0 and 2 still wait or run
    monkeypatch.setattr(slurm, "_slurm_queue", lambda: set(queue))
    first = _submit(executor, ["a", "b", "c"])
    assert "submitted 3 task(s) (jobs 101_0, 101_1, 101_2)" in first
    note = _submit(executor, ["a", "b", "c", "d"])
    assert executor._executor.arrays == [["a", "b", "c"], ["b", "d"]]
    assert "submitted 2 task(s) (jobs 102_0, 102_1); 2 still queued or running" in note
    record = json.loads((executor.folder / slurm.JOBS_FILE).read_text())["jobs"]
    keys = {slurm.item_key(x): x for x in "abcd"}
    assert {keys[k]: v for k, v in record.items()} == {
        "a": "101_0",
        "c": "101_2",
        "b": "102_0",
        "d": "102_1",
    }
    queue.clear()  # everything left the queue: all that is still missing goes again
    _submit(executor, ["a", "c"])
    assert executor._executor.arrays[-1] == ["a", "c"]


def test_nothing_to_submit_when_all_are_queued(executor, monkeypatch):
    monkeypatch.setattr(slurm, "_slurm_queue", lambda: {"101_0"})
    _submit(executor, ["a"])
    note = _submit(executor, ["a"])
    assert note.startswith("submitted 0 task(s); 1 still queued or running (jobs 101_0)")
    assert len(executor._executor.arrays) == 1


def test_an_unreadable_queue_submits_everything_with_a_warning(executor, monkeypatch):
    def broken():
        raise subprocess.CalledProcessError(1, ["squeue"], stderr="slurm_load_jobs error")

    monkeypatch.setattr(slurm, "_slurm_queue", lambda: {"101_0"})
    _submit(executor, ["a"])
    monkeypatch.setattr(slurm, "_slurm_queue", broken)
    with pytest.warns(slurm.QueueWarning, match="squeue could not be read"):
        _submit(executor, ["a"])
    assert executor._executor.arrays == [["a"], ["a"]]


def test_squeue_is_asked_for_this_users_array_tasks(monkeypatch):
    calls = []

    def fake_run(cmd, **kwargs):
        calls.append(cmd)
        return SimpleNamespace(stdout="  101_0\n101_3\n\n202\n", returncode=0)

    monkeypatch.setattr(slurm.subprocess, "run", fake_run)
    assert slurm.active_jobs("slurm", ["101_0", "101_1", "202"]) == {"101_0", "202"}
    assert calls[0][0] == "squeue" and "--array" in calls[0] and "--format=%i" in calls[0]
    assert slurm.active_jobs("slurm", []) == set() and len(calls) == 1

    def missing(cmd, **kwargs):
        raise FileNotFoundError("squeue")

    monkeypatch.setattr(slurm.subprocess, "run", missing)
    assert slurm.active_jobs("slurm", ["101_0"]) is None


def test_a_sweep_task_is_known_by_its_run_folder_and_evaluation(tmp_path):
    config = TrainConfig()
    a = RunTask(config, tmp_path / "run", eval_episodes=5)
    assert slurm.item_key(a) == slurm.item_key(RunTask(config.replace(seed=3), a.run_dir, 5))
    assert slurm.item_key(a) != slurm.item_key(RunTask(config, a.run_dir, 6))
    assert slurm.item_key(a) != slurm.item_key(RunTask(config, Path(tmp_path / "other"), 5))
    assert slurm.item_key(3) == slurm.item_key(3) != slurm.item_key(4)  # plain items: pickles
