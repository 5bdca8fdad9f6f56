"""Run folders never pass stale data off as new: evaluation settings, provenance, damaged
files and TensorBoard events of earlier attempts (issue 29, section 4)."""

from __future__ import annotations

import json
import warnings
from functools import partial
from pathlib import Path

import pandas as pd
import pytest

from sadrl.cli import main
from sadrl.errors import RunClaimedError
from sadrl.runtime.evaluation import EVAL_FILE
from sadrl.runtime.executors import SerialExecutor
from sadrl.runtime.layout import RUN_FILES, is_finished_run
from sadrl.runtime.storage import atomic_write_json, read_json
from sadrl.runtime.sweep import RunTask, grid, run_sweep
from sadrl.training import TrainConfig, train
from sadrl.training.run import PROVENANCE_FILE, run_name

TINY = TrainConfig.from_flat(
    env="sadrl/AdversarialGridWorld-v0",
    algo="dqn",
    timesteps=400,
    episodes=8,
    algo_kwargs={"policy_kwargs": {"net_arch": [8]}, "learning_starts": 50},
)
KWARGS = '{"policy_kwargs": {"net_arch": [8]}, "learning_starts": 50}'


def _sweeper(out: Path):
    """``run_sweep`` of the one-run grid of :data:`TINY` into ``out``, serially."""
    return partial(
        run_sweep, grid(TINY, [0.0], [0]), out, executor=SerialExecutor(), progress=False
    )


def _the_run(out: Path) -> Path:
    (run,) = [p for p in (out / "runs").iterdir() if not p.name.startswith(".")]
    return run


def _training(run: Path) -> dict[str, bytes]:
    return {name: (run / name).read_bytes() for name in RUN_FILES}


def test_a_sweep_with_other_evaluation_settings_re_evaluates_and_keeps_the_training(tmp_path):
    sweep = _sweeper(tmp_path)
    sweep(eval_episodes=3)
    run = _the_run(tmp_path)
    trained = _training(run)
    assert RunTask(TINY.replace(lam=0.0, seed=0), run, 3).is_done()
    assert not RunTask(TINY.replace(lam=0.0, seed=0), run, 5).is_done()
    more = sweep(eval_episodes=5)
    assert more.completed == [run.name] and not more.skipped
    assert len(pd.read_parquet(run / EVAL_FILE)) == 5
    assert _training(run) == trained  # the training is kept
    assert sweep(eval_episodes=5).skipped == [run.name]
    # sampled actions instead of the mode are another evaluation too
    assert sweep(eval_episodes=5, deterministic=False).completed == [run.name]
    assert sweep(eval_episodes=5, deterministic=False).skipped == [run.name]
    assert _training(run) == trained


def test_an_evaluation_without_its_settings_file_is_judged_by_its_table(tmp_path):
    from sadrl.runtime.layout import EVAL_SETTINGS_FILE

    sweep = _sweeper(tmp_path)
    sweep(eval_episodes=3)
    run = _the_run(tmp_path)
    assert read_json(run / EVAL_SETTINGS_FILE)["episodes"] == 3
    (run / EVAL_SETTINGS_FILE).unlink()  # as an evaluation made before the file was
    assert sweep(eval_episodes=3).skipped == [run.name]  # 3 rows: the 3 asked for
    assert sweep(eval_episodes=4).completed == [run.name]
    assert len(pd.read_parquet(run / EVAL_FILE)) == 4


def test_a_truncated_evaluation_is_evaluated_again(tmp_path):
    sweep = _sweeper(tmp_path)
    sweep(eval_episodes=3)
    run = _the_run(tmp_path)
    data = (run / EVAL_FILE).read_bytes()
    (run / EVAL_FILE).write_bytes(data[: len(data) // 2])
    assert sweep(eval_episodes=3).completed == [run.name]
    assert len(pd.read_parquet(run / EVAL_FILE)) == 3


def _made_by(run: Path, **fields: object) -> None:
    atomic_write_json(run / PROVENANCE_FILE, {**read_json(run / PROVENANCE_FILE), **fields})


def test_reusing_runs_made_by_other_code_warns_and_strict_provenance_refuses(tmp_path):
    from sadrl.runtime.provenance import (
        ProvenanceMismatchError,
        ProvenanceWarning,
        provenance_policy,
    )

    sweep = _sweeper(tmp_path)
    sweep()
    run = _the_run(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ProvenanceWarning)
        assert sweep(strict_provenance=True).skipped == [run.name]  # the same code: silent
    _made_by(run, sadrl_version="0.0.1", git_commit="ab" * 20)
    with pytest.warns(ProvenanceWarning, match=r"1 finished run\(s\).*sadrl 0\.0\.1.*abababab"):
        assert sweep().skipped == [run.name]
    with pytest.raises(ProvenanceMismatchError, match=r"sadrl 0\.0\.1"):
        sweep(strict_provenance=True)
    with provenance_policy(strict=True), pytest.raises(ProvenanceMismatchError):
        sweep()  # what reproduce(strict_provenance=True) sets for its sweeps
    (run / PROVENANCE_FILE).unlink()  # a run made before runs recorded their provenance
    with pytest.warns(ProvenanceWarning, match="no provenance.json"):
        sweep()
    assert _the_run(tmp_path) == run and (run / "model.zip").is_file()


def _sweep_argv(out: Path, *extra: str) -> list[str]:
    return [
        "sweep",
        "--env",
        TINY.env,
        "--algo",
        "dqn",
        "--timesteps",
        "400",
        "--episodes",
        "8",
        "--algo-kwargs",
        KWARGS,
        "--lams",
        "0",
        "--workers",
        "1",
        "--no-progress",
        "--out",
        str(out),
        *extra,
    ]


def test_the_sweep_command_warns_in_one_line_and_refuses_with_strict_provenance(tmp_path, capsys):
    assert main(_sweep_argv(tmp_path)) == 0
    run = _the_run(tmp_path)
    _made_by(run, git_commit="cd" * 20)
    capsys.readouterr()
    assert main(_sweep_argv(tmp_path)) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("sadrl: warning: 1 finished run(s)"), err
    assert main(_sweep_argv(tmp_path, "--strict-provenance")) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("sadrl: error: ") and "cdcdcdcd" in err[0], err


def test_a_run_whose_files_do_not_read_back_is_unfinished_and_rebuilt(tmp_path):
    sweep = _sweeper(tmp_path)
    sweep()
    run = _the_run(tmp_path)
    clean = pd.read_parquet(run / "episodes.parquet")
    data = (run / "episodes.parquet").read_bytes()
    (run / "episodes.parquet").write_bytes(data[: len(data) // 2])
    assert not is_finished_run(run)
    with pytest.warns(UserWarning, match=r"1 run folder\(s\).*episodes\.parquet"):
        result = sweep()
    assert result.completed == [run.name] and not result.failed
    pd.testing.assert_frame_equal(pd.read_parquet(run / "episodes.parquet"), clean)
    assert not [p for p in (tmp_path / "runs").iterdir() if p.name.startswith(".")]
    text = (run / "config.json").read_text()
    (run / "config.json").write_text(text[: len(text) // 2])
    assert not is_finished_run(run)
    (run / "config.json").write_text(text)
    assert is_finished_run(run)


def test_tensorboard_events_are_those_of_the_attempt_that_built_the_run(tmp_path):
    pytest.importorskip("tensorboard")
    config = TINY.replace(lam=0.0, seed=0)
    out = tmp_path / "runs" / run_name(config)
    logs = tmp_path / "tb"
    folder = logs / out.name
    folder.mkdir(parents=True)
    out.parent.mkdir(parents=True)
    dead = folder / "events.out.tfevents.1.deadhost.99999.0"  # a killed attempt's
    dead.write_bytes(b"events of a killed attempt")
    # another host holds a live claim: this attempt loses and writes no events
    claim = out.parent / f".{out.name}.claim"
    claim.write_text(json.dumps({"host": "far-node", "pid": 1, "token": "beef"}))
    with pytest.raises(RunClaimedError):
        train(config, out, tensorboard=logs)
    assert sorted(folder.iterdir()) == [dead]
    claim.unlink()  # its holder finished without building it (e.g. killed)
    train(config, out, tensorboard=logs)
    events = sorted(folder.iterdir())
    assert len(events) == 1 and events[0] != dead and events[0].stat().st_size > 0
