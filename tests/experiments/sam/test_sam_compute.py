"""The Sharks and Minnows compute step: worker tasks, and a second finish runs nothing."""

from __future__ import annotations

import pytest
from sam_smoke_copies import caches, without_sam_models

from sadrl.experiments import sam
from sadrl.experiments.sam import PRESETS
from sadrl.runtime.executors import SerialExecutor


def test_task_records_cross_processes_by_name(tmp_path):
    task = sam.NoiseTask(str(tmp_path / "run"), 16)
    assert task.episodes == 16 and not task.is_done()
    base = sam.BaseTask(0, PRESETS["smoke"], str(tmp_path / "seed0"))
    assert base.seed == 0 and base.preset is PRESETS["smoke"] and not base.is_done()
    (tmp_path / "seed0").mkdir()
    (tmp_path / "seed0" / "model.zip").write_bytes(b"")
    assert base.is_done()
    with pytest.raises(AttributeError):
        task.episodes = 3  # type: ignore[misc]


def test_finish_again_runs_no_policy(sam_smoke, tmp_path):
    copy = without_sam_models(sam_smoke, tmp_path / "sam")
    before = caches(copy)
    sam.finish(copy, PRESETS["smoke"], executor=SerialExecutor(), progress=False)
    assert caches(copy) == before
