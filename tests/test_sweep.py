"""Sweeps: the grid, skipping finished runs, and resuming after a kill."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pandas as pd

from sadrl.evaluation import EVAL_FILE
from sadrl.executors import SerialExecutor
from sadrl.sweep import grid, run_sweep
from sadrl.training import TrainConfig

TINY = TrainConfig(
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
