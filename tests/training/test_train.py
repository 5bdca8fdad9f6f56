"""The five SB3 algorithms train through the wrapper; run folders, recorder and callback."""

from __future__ import annotations

import json

import pandas as pd
import pytest
from stable_baselines3.common.logger import Logger

from sadrl.errors import IncompatibleSpaceError, OutputError, UnknownNameError
from sadrl.training import TrainConfig, make_vec_env, train
from sadrl.training.algorithms import make_model
from sadrl.training.callbacks import SadrlCallback
from sadrl.training.run import is_finished_run, run_name
from sadrl.wrappers.recording import COLUMNS

TINY = {"policy_kwargs": {"net_arch": [8]}}
CASES = {
    "dqn": ("CartPole-v1", {**TINY, "learning_starts": 50, "train_freq": 4}),
    "ppo": ("CartPole-v1", {**TINY, "n_steps": 64, "batch_size": 32, "n_epochs": 2}),
    "a2c": ("CartPole-v1", {**TINY, "n_steps": 8}),
    "sac": ("Pendulum-v1", {**TINY, "learning_starts": 50, "buffer_size": 1000}),
    "td3": ("Pendulum-v1", {**TINY, "learning_starts": 50, "buffer_size": 1000}),
}


@pytest.mark.parametrize("algo", list(CASES))
def test_each_algorithm_trains_through_the_wrapper(algo, tmp_path):
    env, kwargs = CASES[algo]
    config = TrainConfig.from_flat(
        env=env, algo=algo, lam=0.5, reward="additive", timesteps=450, seed=0, algo_kwargs=kwargs
    )
    out = train(config, tmp_path / "run")
    assert is_finished_run(out)
    frame = pd.read_parquet(out / "episodes.parquet")
    assert list(frame.columns) == list(COLUMNS)
    assert len(frame) >= 2
    assert frame["surrogate_accuracy"].between(0, 1).all()
    assert (frame["deception"] == 1 - frame["surrogate_accuracy"]).all()
    assert frame["timesteps"].is_monotonic_increasing
    assert (frame["algo"] == algo).all() and (frame["lam"] == 0.5).all()
    assert json.loads((out / "config.json").read_text())["algo"] == algo


def test_same_seed_same_training_episodes(tmp_path):
    config = TrainConfig.from_flat(timesteps=300, algo_kwargs=CASES["ppo"][1], reward="additive")
    a = pd.read_parquet(train(config, tmp_path / "a") / "episodes.parquet")
    b = pd.read_parquet(train(config, tmp_path / "b") / "episodes.parquet")
    pd.testing.assert_frame_equal(a.drop(columns="run_id"), b.drop(columns="run_id"))


def test_callback_logs_the_sadrl_keys():
    config = TrainConfig.from_flat(
        timesteps=128, algo_kwargs=CASES["ppo"][1], reward="additive", n_envs=2
    )
    venv = make_vec_env(config)
    model = make_model("ppo", venv, seed=0, algo_kwargs=config.algo_kwargs)
    seen = {}

    class Spy(Logger):
        def record_mean(self, key, value, exclude=None):
            seen.setdefault(key, []).append(value)
            super().record_mean(key, value, exclude)

    model.set_logger(Spy(folder=None, output_formats=[]))
    model.learn(128, callback=SadrlCallback())
    assert {"sadrl/surrogate_accuracy", "sadrl/deception"} <= set(seen)
    assert all(0 <= v <= 1 for v in seen["sadrl/deception"])


def test_incompatible_algorithm_and_unknown_names(tmp_path):
    with pytest.raises(IncompatibleSpaceError):
        train(
            TrainConfig.from_flat(env="CartPole-v1", algo="sac", reward="additive"), tmp_path / "x"
        )
    with pytest.raises(UnknownNameError):
        train(TrainConfig.from_flat(env="NoSuchEnv-v9", reward="additive"), tmp_path / "y")
    with pytest.raises(UnknownNameError):
        TrainConfig.from_flat(algo="ddpg")
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


def test_existing_results_are_never_overwritten(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "keep.txt").write_text("precious")
    with pytest.raises(OutputError):
        train(TrainConfig.from_flat(timesteps=64, reward="additive"), out)
    assert (out / "keep.txt").read_text() == "precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_run_name():
    config = TrainConfig.from_flat(env="sadrl/AdversarialGridWorld-v0", algo="dqn", lam=0.8, seed=3)
    name = run_name(config)
    prefix, digest = name.rsplit("__", 1)
    assert prefix == "sadrl-AdversarialGridWorld-v0__dqn__lam0.8__seed3"
    assert len(digest) == 8 and int(digest, 16) >= 0
    # configs that differ only outside the readable prefix never share a folder
    for change in (
        {"surrogate": "knn"},
        {"reward": "additive"},
        {"env_kwargs": {"observer_p": 0.9}},
        {"algo_kwargs": {"gamma": 0.9}},
        {"timesteps": 3000},
    ):
        assert run_name(config.replace(**change)) != name
    assert run_name(config.replace()) == name
