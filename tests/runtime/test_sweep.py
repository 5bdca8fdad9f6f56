"""Sweeps: the grid, skipping finished runs, and resuming after a kill."""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

import sadrl.runtime.sweep
from sadrl.runtime.evaluation import EVAL_FILE
from sadrl.runtime.executors import Outcome, SerialExecutor
from sadrl.runtime.storage import atomic_write_json, building_folder
from sadrl.runtime.sweep import RunTask, grid, run_sweep
from sadrl.training import TrainConfig
from sadrl.training.run import run_name

TINY = TrainConfig.from_flat(
    env="sadrl/AdversarialGridWorld-v0",
    algo="dqn",
    timesteps=400,
    episodes=8,
    algo_kwargs={"policy_kwargs": {"net_arch": [8]}, "learning_starts": 50},
)


def test_grid_is_lambda_major():
    configs = grid(TINY, [0.0, 0.5], [1, 2])
    assert [(c.lam, c.seed) for c in configs] == [(0.0, 1), (0.0, 2), (0.5, 1), (0.5, 2)]


def test_finished_runs_are_skipped_and_stale_temporaries_ignored(tmp_path):
    configs = grid(TINY, [0.0, 1.0], [0])
    first = run_sweep(configs, tmp_path, eval_episodes=3, executor=SerialExecutor(), progress=False)
    assert len(first.completed) == 2 and not first.failed
    runs = sorted((tmp_path / "runs").iterdir())
    # a killed worker leaves a temporary folder and a temporary eval file behind
    (tmp_path / "runs" / f".{runs[0].name}.tmp-99999").mkdir()
    (runs[1] / EVAL_FILE).rename(runs[1] / f".{EVAL_FILE}.x.tmp.parquet")
    second = run_sweep(
        configs, tmp_path, eval_episodes=3, executor=SerialExecutor(), progress=False
    )
    assert second.skipped == [runs[0].name] and second.completed == [runs[1].name]
    assert (runs[1] / EVAL_FILE).is_file()


def _dead_claim(path: Path) -> Path:
    """A claim on ``path`` as a builder killed before releasing it leaves one."""
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    owner = {"host": socket.gethostname(), "pid": dead.pid, "token": "d" * 16, "started": 0.0}
    claim = path.parent / f".{path.name}.claim"
    claim.write_text(json.dumps(owner), encoding="utf-8")
    return claim


def test_a_resumed_sweep_removes_the_claims_of_builders_killed_after_finishing(tmp_path):
    configs = grid(TINY, [0.0], [0])
    run_sweep(configs, tmp_path, eval_episodes=3, executor=SerialExecutor(), progress=False)
    (run,) = (tmp_path / "runs").iterdir()
    claims = [_dead_claim(run), _dead_claim(run / EVAL_FILE)]
    again = run_sweep(configs, tmp_path, eval_episodes=3, executor=SerialExecutor(), progress=False)
    assert again.skipped == [run.name]
    assert not any(c.exists() for c in claims)
    assert not [p for p in (tmp_path / "runs").iterdir() if p.name.startswith(".")]


def _sweep_cmd(out) -> list[str]:
    return [
        sys.executable,
        "-m",
        "sadrl.cli",
        "sweep",
        "--env",
        TINY.env,
        "--algo",
        "dqn",
        "--timesteps",
        "3000",
        "--episodes",
        "40",
        "--lams",
        "0,0.5,1",
        "--seeds",
        "0",
        "--algo-kwargs",
        '{"policy_kwargs": {"net_arch": [8]}, "learning_starts": 50}',
        "--eval-episodes",
        "5",
        "--workers",
        "1",
        "--no-progress",
        "--out",
        str(out),
    ]


def _episodes(root) -> dict[str, pd.DataFrame]:
    return {
        p.name: pd.read_parquet(p / "episodes.parquet") for p in sorted((root / "runs").iterdir())
    }


def test_a_killed_sweep_resumes_to_the_same_finished_runs(tmp_path):
    killed, clean = tmp_path / "killed", tmp_path / "clean"
    proc = subprocess.Popen(_sweep_cmd(killed), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        finished = [p for p in (killed / "runs").glob("*") if not p.name.startswith(".")]
        if finished:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    subprocess.run(_sweep_cmd(killed), check=True, capture_output=True)
    subprocess.run(_sweep_cmd(clean), check=True, capture_output=True)
    a, b = _episodes(killed), _episodes(clean)
    assert sorted(a) == sorted(b) and len(a) == 3
    for name in a:
        pd.testing.assert_frame_equal(a[name], b[name])
        assert (killed / "runs" / name / EVAL_FILE).is_file()
    assert not [p for p in (killed / "runs").iterdir() if p.name.startswith(".")]


def _concurrent_cmd(out) -> list[str]:
    cmd = _sweep_cmd(out)
    cmd[cmd.index("0,0.5,1")] = "0,1"
    return cmd


def test_two_sweeps_on_one_out_train_every_run_once(tmp_path):
    out = tmp_path / "shared"
    first = subprocess.Popen(_concurrent_cmd(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    time.sleep(1.5)
    second = subprocess.Popen(_concurrent_cmd(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    outputs = [p.communicate(timeout=300) for p in (first, second)]
    assert [p.returncode for p in (first, second)] == [0, 0], [e for _, e in outputs]
    done = [int(o.decode().split(" run(s) done")[0].split()[-1]) for o, _ in outputs]
    assert sum(done) == 2  # each run trained by exactly one of the two sweeps
    runs = [p for p in (out / "runs").iterdir() if not p.name.startswith(".")]
    assert len(runs) == 2
    for run in runs:
        for name in ("config.json", "episodes.parquet", "model.zip", EVAL_FILE):
            assert (run / name).is_file()
    assert not [p for p in (out / "runs").iterdir() if p.name.startswith(".")]
    third = subprocess.run(_concurrent_cmd(out), capture_output=True, text=True, check=True)
    assert "0 run(s) done, 2 already finished" in third.stdout


def test_resume_refuses_a_finished_run_made_with_other_settings(tmp_path):
    from sadrl.errors import ConfigMismatchError
    from sadrl.runtime.storage import atomic_write_json, read_json

    configs = grid(TINY, [0.0], [0])
    run_sweep(configs, tmp_path, executor=SerialExecutor(), progress=False)
    run = next((tmp_path / "runs").iterdir())
    stored = read_json(run / "config.json")
    atomic_write_json(run / "config.json", {**stored, "timesteps": 3000})
    with pytest.raises(ConfigMismatchError, match="timesteps"):
        run_sweep(configs, tmp_path, executor=SerialExecutor(), progress=False)
    # a config that differs only in the reward or env arguments gets its own folder
    other = [c.replace(reward="additive", env_kwargs={"observer_p": 0.9}) for c in configs]
    result = run_sweep(other, tmp_path / "b", executor=SerialExecutor(), progress=False)
    assert result.completed and result.completed[0] != run.name


def test_a_bad_worker_count_or_empty_grid_writes_nothing(tmp_path):
    from sadrl.errors import InvalidParameterError

    with pytest.raises(InvalidParameterError, match="workers"):
        run_sweep(grid(TINY, [0.0], [0]), tmp_path / "a", workers=-1, progress=False)
    with pytest.raises(InvalidParameterError, match="no runs"):
        run_sweep([], tmp_path / "b", progress=False)
    assert list(tmp_path.iterdir()) == []


class _Recording:
    """An executor that records the tasks handed to it and runs none of them."""

    def __init__(self) -> None:
        self.tasks: list[RunTask] = []

    def map_unordered(self, fn, items):
        for item in items:
            self.tasks.append(item)
            yield item, Outcome(result="done")


def test_the_paths_handed_to_workers_are_absolute(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    configs = grid(TINY, [0.0, 1.0], [0])
    executor = _Recording()
    result = run_sweep(configs, "rel/out", executor=executor, progress=False)
    runs = Path.cwd() / "rel" / "out" / "runs"
    assert [t.run_dir for t in executor.tasks] == [runs / run_name(c) for c in configs]
    assert all(t.run_dir.is_absolute() for t in executor.tasks)
    # run names and configs are unchanged
    assert [t.config for t in executor.tasks] == configs
    assert result.completed == [run_name(c) for c in configs]
    assert RunTask(TINY, Path("x")).run_dir == Path.cwd() / "x"


def test_a_relative_init_model_reaches_workers_absolute_under_the_same_run_name(
    tmp_path, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    configs = grid(TINY.replace(init_model="base/seed0/model.zip"), [0.5], [0, 1])
    executor = _Recording()
    run_sweep(configs, "out", executor=executor, progress=False)
    model = str(tmp_path / "base" / "seed0" / "model.zip")
    assert [t.config for t in executor.tasks] == [c.replace(init_model=model) for c in configs]
    assert [t.run_dir.name for t in executor.tasks] == [run_name(c) for c in configs]
    assert [run_name(t.config) for t in executor.tasks] == [run_name(c) for c in configs]
    absolute = grid(TINY.replace(init_model=model), [0.5], [0])
    executor = _Recording()
    run_sweep(absolute, "out2", executor=executor, progress=False)
    assert executor.tasks[0].config == absolute[0]  # an absolute path is left as it is


def _finish(run_dir: Path, config: TrainConfig) -> None:
    """A finished run folder, as a duplicate on another host leaves it (its files read
    back; the model is a stand-in)."""
    run_dir.mkdir()
    atomic_write_json(run_dir / "config.json", config.to_dict())
    pd.DataFrame({"episode": [0]}).to_parquet(run_dir / "episodes.parquet")
    (run_dir / "model.zip").write_bytes(b"x")


@pytest.mark.parametrize(
    ("duplicate", "eval_episodes", "outcome"),
    [
        ("finished it while we trained", 0, "skipped"),
        ("finished it while we trained", 3, "elsewhere"),  # the finisher evaluates it
        ("holds a live claim on another host", 0, "elsewhere"),
    ],
)
def test_a_run_that_loses_the_race_to_a_duplicate_is_done_elsewhere_not_failed(
    tmp_path, monkeypatch, duplicate, eval_episodes, outcome
):
    config = TINY.replace(lam=0.0, seed=0)
    run = tmp_path / "runs" / run_name(config)

    def fake_train(config: TrainConfig, out: Path, **_: object) -> Path:
        with building_folder(out) as tmp:  # no training: only the race
            atomic_write_json(tmp / "config.json", config.to_dict())
            if duplicate.startswith("finished"):
                _finish(out, config)
        return out

    monkeypatch.setattr(sadrl.runtime.sweep, "train", fake_train)
    if duplicate.startswith("holds"):
        run.parent.mkdir(parents=True)
        claim = {"host": "far-node", "pid": 1, "token": "beef"}
        (run.parent / f".{run.name}.claim").write_text(json.dumps(claim))
    result = run_sweep(
        [config], tmp_path, eval_episodes=eval_episodes, executor=SerialExecutor(), progress=False
    )
    assert not result.failed and not result.completed
    assert getattr(result, outcome) == [run.name]
    assert not list(run.parent.glob(".*.tmp-*"))  # our temporary folder is gone


def test_a_sweep_result_check_names_failures_and_runs_built_elsewhere():
    from sadrl.errors import RunClaimedError, RunFailedError
    from sadrl.runtime.sweep import SweepResult

    SweepResult(completed=["a"], skipped=["b"]).check()  # nothing to say
    with pytest.raises(RunFailedError, match=r"1 run\(s\) failed, e\.g\. ValueError: bad"):
        SweepResult(failed={"a": "ValueError: bad\ntraceback"}).check()
    with pytest.raises(RunClaimedError, match=r"2 run\(s\) are being built"):
        SweepResult(elsewhere=["a", "b"]).check()
