"""Resume checkpoints (``checkpoint_every``): a killed run resumed equals an uninterrupted one.

Bit for bit, for DQN (SB3's replay-buffer algorithm, here the lean update) and PPO, on
one env, on a DummyVecEnv of two and on the grid world's batched VecEnv, with the
scorer's memory, adaptive λ, mode scoring and reward normalisation too: the whole
``episodes.parquet`` (it holds no wall-clock column) and the final weights. A kill is
an exception raised from the episode callback some episodes after a checkpoint (the
second tier also kills a process with SIGKILL), so the resumed run redoes the steps
the killed one made after it.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import torch as th

from sadrl.errors import ConfigMismatchError, InvalidParameterError
from sadrl.runtime.layout import is_finished_run
from sadrl.training import TrainConfig, train
from sadrl.training import run as run_module
from sadrl.training.algorithms import load_model
from sadrl.training.callbacks import SadrlCallback
from sadrl.training.resume import STATE_FILE, ResumeWarning, latest_resume, resume_folder
from sadrl.training.run import check_same_config, run_name

TINY = {"policy_kwargs": {"net_arch": [8]}}
GRID = "sadrl/AdversarialGridWorld-v0"
CASES = {
    "dqn": dict(
        algo="dqn", timesteps=800, algo_kwargs={**TINY, "learning_starts": 50, "buffer_size": 2000}
    ),
    # the scorer's memory and adaptive λ, mode scoring, VecNormalize's running statistics
    "dqn-options": dict(
        algo="dqn",
        timesteps=800,
        n_envs=2,
        algo_kwargs={**TINY, "learning_starts": 50, "buffer_size": 2000},
        score_on="mode",
        memory=2,
        target_accuracy=0.6,
        normalize_reward=True,
    ),
    "ppo-2envs": dict(
        algo="ppo",
        timesteps=1200,
        n_envs=2,
        algo_kwargs={**TINY, "n_steps": 32, "batch_size": 32, "n_epochs": 2},
    ),
    "ppo-native": dict(
        algo="ppo",
        timesteps=2400,
        n_envs=4,
        vec_env="native",
        algo_kwargs={**TINY, "n_steps": 16, "batch_size": 32, "n_epochs": 2},
    ),
}


def _config(case: str, **changes) -> TrainConfig:
    return TrainConfig.from_flat(env=GRID, seed=1, **{**CASES[case], **changes})


class Killed(Exception):
    """Stands for a wall-time limit: raised from inside training."""


def _killer(at: int) -> type[SadrlCallback]:
    class Killer(SadrlCallback):
        def _on_step(self) -> bool:
            going = super()._on_step()
            if self.episodes >= at:
                raise Killed(f"killed after {at} episodes")
            return going

    return Killer


def _killed(config: TrainConfig, out: Path, at: int, monkeypatch) -> None:
    with monkeypatch.context() as patch:
        patch.setattr(run_module, "SadrlCallback", _killer(at))
        with pytest.raises(Killed):
            train(config, out)
    assert not out.exists() and latest_resume(out) is not None


def _same_run(a: Path, b: Path, algo: str) -> None:
    """The same episodes table and the same final weights (run ids: same folder name)."""
    pd.testing.assert_frame_equal(
        pd.read_parquet(a / "episodes.parquet"), pd.read_parquet(b / "episodes.parquet")
    )
    wa = load_model(algo, a / "model.zip").policy.state_dict()
    wb = load_model(algo, b / "model.zip").policy.state_dict()
    assert wa.keys() == wb.keys() and all(th.equal(wa[k], wb[k]) for k in wa)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """Each case trained once without checkpoints (``run/`` under its own folder)."""
    root = tmp_path_factory.mktemp("uninterrupted")
    return {case: train(_config(case), root / case / "run") for case in CASES}


@pytest.mark.parametrize("case", list(CASES))
def test_a_killed_run_resumes_to_the_uninterrupted_result(
    case, uninterrupted, tmp_path, monkeypatch
):
    config = _config(case, checkpoint_every=3)
    out = tmp_path / "run"
    _killed(config, out, at=10, monkeypatch=monkeypatch)
    resumed_from = int(latest_resume(out).name[2:])
    assert 3 <= resumed_from < 10  # the kill came after the checkpoint: steps are redone
    train(config, out)
    assert is_finished_run(out) and not resume_folder(out).exists()
    _same_run(uninterrupted[case], out, config.algo)
    record = json.loads((out / "train.json").read_text())
    assert record["resumed_at_episode"] == resumed_from and record["timesteps"] >= config.timesteps


def test_checkpoints_do_not_change_the_run_or_its_name(uninterrupted, tmp_path):
    plain = _config("dqn")
    config = plain.replace(checkpoint_every=2)
    assert run_name(config) == run_name(plain)
    check_same_config(uninterrupted["dqn"], config)  # a finished run without them matches
    out = train(config, tmp_path / "run")  # checkpoints written, never used
    _same_run(uninterrupted["dqn"], out, "dqn")
    assert json.loads((out / "config.json").read_text())["checkpoint_every"] == 2


def test_a_sweep_run_again_resumes_its_killed_run(uninterrupted, tmp_path, monkeypatch):
    from sadrl.runtime.executors import SerialExecutor
    from sadrl.runtime.sweep import run_sweep

    configs = [_config("dqn", checkpoint_every=3)]
    with monkeypatch.context() as patch:
        patch.setattr(run_module, "SadrlCallback", _killer(10))
        first = run_sweep(configs, tmp_path, executor=SerialExecutor(), progress=False)
    assert (
        list(first.failed) == [run_name(configs[0])]
        and "Killed" in first.failed[run_name(configs[0])]
    )
    out = tmp_path / "runs" / run_name(configs[0])
    assert latest_resume(out) is not None
    second = run_sweep(configs, tmp_path, executor=SerialExecutor(), progress=False)
    assert second.completed == [out.name] and not resume_folder(out).exists()
    assert "resumed_at_episode" in json.loads((out / "train.json").read_text())
    pd.testing.assert_frame_equal(
        pd.read_parquet(uninterrupted["dqn"] / "episodes.parquet").drop(columns="run_id"),
        pd.read_parquet(out / "episodes.parquet").drop(columns="run_id"),
    )


def test_model_snapshots_written_before_the_kill_are_kept(tmp_path, monkeypatch):
    config = _config("dqn", episodes=30, checkpoints=3)
    plain = train(config, tmp_path / "plain" / "run")
    out = tmp_path / "run"
    _killed(config.replace(checkpoint_every=4), out, at=17, monkeypatch=monkeypatch)
    train(config.replace(checkpoint_every=4), out)
    _same_run(plain, out, "dqn")
    names = sorted(p.name for p in (out / "checkpoints").iterdir())
    assert (
        names
        == sorted(p.name for p in (plain / "checkpoints").iterdir())
        == [
            "ckpt01.zip",
            "ckpt02.zip",
            "ckpt03.zip",
        ]
    )
    for name in names:
        a = load_model("dqn", plain / "checkpoints" / name).policy.state_dict()
        b = load_model("dqn", out / "checkpoints" / name).policy.state_dict()
        assert all(th.equal(a[k], b[k]) for k in a)


def test_a_checkpoint_of_other_settings_is_refused_and_a_damaged_one_ignored(
    uninterrupted, tmp_path, monkeypatch
):
    config = _config("dqn", checkpoint_every=3)
    out = tmp_path / "run"
    _killed(config, out, at=7, monkeypatch=monkeypatch)
    with pytest.raises(ConfigMismatchError, match="timesteps differ"):
        train(config.replace(timesteps=900), out)
    assert latest_resume(out) is not None  # kept: it is still the right run's
    (latest_resume(out) / STATE_FILE).write_bytes(b"truncated")
    with pytest.warns(ResumeWarning, match="does not read back"):
        train(config, out)  # from the beginning: the same result
    _same_run(uninterrupted["dqn"], out, "dqn")


@pytest.mark.parametrize("bad", [-1, 1.5, True, "3"])
def test_checkpoint_every_is_checked(bad):
    with pytest.raises(InvalidParameterError, match="checkpoint_every"):
        TrainConfig(checkpoint_every=bad)
    for off in (None, 0):
        assert TrainConfig(checkpoint_every=off).checkpoint_every == off
    for inexact in ("use_sde", "act_per_episode"):  # their state is not in a checkpoint
        with pytest.raises(InvalidParameterError, match=f"cannot resume {inexact}"):
            TrainConfig(algo="dqn", checkpoint_every=5, algo_kwargs={inexact: True})


@pytest.mark.parametrize("command", ["train", "sweep"])
def test_both_commands_take_the_flag(command, capsys):
    from sadrl.cli import main

    with pytest.raises(SystemExit):
        main([command, "--help"])
    assert "--checkpoint-every" in capsys.readouterr().out


KILL_SCRIPT = """
import json, os, signal, sys
from sadrl.runtime.executors import init_process
init_process()
from sadrl.training import TrainConfig, run, train
from sadrl.training.callbacks import SadrlCallback

class Kill(SadrlCallback):
    def _on_step(self):
        going = super()._on_step()
        if self.episodes >= int(sys.argv[3]):
            os.kill(os.getpid(), signal.SIGKILL)
        return going

run.SadrlCallback = Kill
train(TrainConfig.from_dict(json.loads(sys.argv[1])), sys.argv[2])
"""


@pytest.mark.slow
def test_a_sigkilled_run_resumes_over_its_dead_claim(uninterrupted, tmp_path):
    config = _config("ppo-2envs", checkpoint_every=3)
    out = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    killed = subprocess.run(
        [sys.executable, "-c", KILL_SCRIPT, json.dumps(config.to_dict()), str(out), "10"],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert killed.returncode == -signal.SIGKILL, killed.stderr
    left = sorted(p.name for p in tmp_path.iterdir())
    assert ".run.claim" in left and any(n.startswith(".run.tmp-") for n in left)
    train(config, out)  # takes the dead claim over, removes the dead temporary folder
    _same_run(uninterrupted["ppo-2envs"], out, "ppo")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]
