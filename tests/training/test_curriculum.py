"""The curriculum's stage rule, and a tiny curriculum run through the native VecEnv."""

from __future__ import annotations

import pandas as pd
import pytest

from sadrl.errors import InvalidParameterError
from sadrl.runtime.storage import read_json
from sadrl.training import TrainConfig
from sadrl.training.curriculum import Curriculum, should_advance, train_curriculum

STAGES = ({"shark_policy": "stationary"}, {"shark_policy": "pursuit", "shark_speed_fraction": 1.0})


def test_advances_when_the_window_reaches_the_criterion():
    c = Curriculum(STAGES, advance_at=0.75, window=4, max_episodes=10)
    assert not should_advance([True] * 3, c)  # window not full yet
    assert not should_advance([True, True, False, True, False], c)  # last 4: 50 %
    assert should_advance([False, True, True, False, True, True], c)  # last 4: 75 %


def test_advances_at_the_cap_whatever_the_success():
    c = Curriculum(STAGES, advance_at=0.9, window=4, max_episodes=10)
    assert not should_advance([False] * 9, c)
    assert should_advance([False] * 10, c)


def test_curriculum_validation():
    with pytest.raises(InvalidParameterError):
        Curriculum(())
    with pytest.raises(InvalidParameterError):
        Curriculum(STAGES, advance_at=0.0)
    with pytest.raises(InvalidParameterError):
        Curriculum(STAGES, window=50, max_episodes=10)


def test_train_curriculum_goes_through_every_stage(tmp_path):
    config = TrainConfig.from_flat(
        env="sadrl/SharksAndMinnows-v0",
        algo="ppo",
        lam=0.0,
        vec_env="native",
        n_envs=8,
        normalize_reward=True,
        timesteps=10**6,
        algo_kwargs={
            "n_steps": 32,
            "batch_size": 128,
            "n_epochs": 1,
            "policy_kwargs": {"net_arch": [8]},
        },
    )
    c = Curriculum(STAGES, names=("still", "chase"), window=4, max_episodes=8, chunk_steps=512)
    out = train_curriculum(config, c, tmp_path / "base")
    for name in ("model.zip", "vecnormalize.pkl", "episodes.parquet", "curriculum.json"):
        assert (out / name).is_file()
    log = read_json(out / "curriculum.json")["stages"]
    assert [s["stage"] for s in log] == ["still", "chase"]
    assert log[0]["params"] == {"shark_policy": "stationary"}
    phases = pd.read_parquet(out / "episodes.parquet")["phase"].unique().tolist()
    assert phases == ["curriculum:still", "curriculum:chase"]
    assert not list(tmp_path.glob(".base.tmp-*"))
