"""The methods study's set-up: every objective in the smoke preset, valid runs, names."""

from __future__ import annotations

import pytest

from sadrl.deception import OBJECTIVES
from sadrl.experiments.methods import GRID_METHODS, PRESETS, grid_config
from sadrl.experiments.methods.compute import grid_runs, judge_tasks, sam_runs
from sadrl.training.run import run_name


def test_the_smoke_preset_runs_every_objective_and_both_ways_of_scoring():
    methods = PRESETS["smoke"].methods()
    assert {m.objective for m in methods} == set(OBJECTIVES)
    assert {m.score_on for m in methods} == {"taken", "mode"}
    assert {m.algo for m in methods if m.is_honest} == {"dqn", "ppo"}


@pytest.mark.parametrize("method", GRID_METHODS, ids=lambda m: m.name)
def test_every_grid_method_is_a_valid_run_on_the_decoy_world(method):
    config = grid_config(method, 3, 0, 100)
    assert config.env_kwargs == {"decoys": 3} and config.reward == "additive"
    assert config.objective == method.objective and config.beta == method.beta
    assert config.vec_env == "native" and config.episodes == 100


def test_runs_have_distinct_names_and_each_agent_is_judged_beside_its_honest_learner(tmp_path):
    preset = PRESETS["quick"]
    planned = grid_runs(preset) + sam_runs(preset, tmp_path)
    names = [run_name(p.config) for p in planned]
    assert len(set(names)) == len(names)
    tasks = judge_tasks(tmp_path, preset)
    assert len(tasks) == len(planned)
    for p, task in zip(planned, tasks, strict=True):
        assert (p.method.is_honest) == (task.run_dir == task.honest_dir)


def test_sam_runs_continue_from_the_sam_study_bases_and_its_lambda_runs_are_reused(tmp_path):
    from sadrl.experiments import sam

    preset = PRESETS["smoke"]
    ours = {run_name(p.config) for p in sam_runs(preset, tmp_path) if p.method.score_on == "taken"}
    study = sam.PRESETS[preset.sam_preset]
    theirs = {run_name(c) for c in sam.configs(study, tmp_path / "sam")}
    assert ours and ours <= theirs  # the SaM study's λ runs, found where it ran
    for p in sam_runs(preset, tmp_path):
        assert p.config.init_model.startswith(str(tmp_path / "sam" / "base"))
