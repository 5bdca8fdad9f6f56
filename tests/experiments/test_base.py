"""sweep_experiment: every run's config is checked before its preparing step builds
anything."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from sadrl.errors import SadrlError
from sadrl.experiments.base import sweep_experiment
from sadrl.runtime.executors import SerialExecutor
from sadrl.training.config import TrainConfig


def test_a_bad_config_fails_before_the_prepare_step_runs(tmp_path):
    prepared = []
    bad = TrainConfig.from_flat(env="NoSuchEnv-v9", algo="ppo", reward="additive")
    experiment = sweep_experiment(
        {"x": SimpleNamespace(eval_episodes=1)},
        lambda preset, out: [bad],
        lambda *args: tmp_path / "report.md",
        prepare=lambda out, preset, **kw: prepared.append(out),
    )
    with pytest.raises(SadrlError, match="NoSuchEnv"):
        experiment.run(tmp_path, SimpleNamespace(eval_episodes=1), executor=SerialExecutor())
    assert prepared == [] and list(tmp_path.iterdir()) == []
