"""The memory study's presets and agent kinds."""

from __future__ import annotations

import dataclasses

import pytest

from sadrl.experiments import memory
from sadrl.experiments.memory import BASELINE, PRESETS
from sadrl.experiments.presets import StudyPreset


def test_paper_preset_has_the_issues_agents():
    p = PRESETS["paper"]
    agw = memory.kinds(p, "agw")
    assert agw[0].name == BASELINE
    assert sum(k.memory == 0 and not k.adaptive for k in agw) == 3  # baseline + two λ
    assert sum(k.memory > 0 and not k.adaptive for k in agw) == 2
    assert sorted(k.target for k in agw if k.adaptive) == [0.5, 0.6]
    assert len(p.agw_seeds) >= 5 and len(p.sam_seeds) >= 3
    sam_kinds = memory.kinds(p, "sam")
    assert {(k.lam, k.memory) for k in sam_kinds if not k.adaptive} == {
        (0.0, 0),
        (0.5, 0),
        (0.5, 20),
    }
    assert [k.target for k in sam_kinds if k.adaptive] == [0.55]


def test_presets_are_keyword_only_study_presets_under_both_names():
    assert memory.BeyondPreset is memory.MemoryPreset
    assert all(isinstance(p, StudyPreset) and p.note for p in PRESETS.values())
    fields = [f.name for f in dataclasses.fields(memory.MemoryPreset)]
    with pytest.raises(TypeError):
        memory.MemoryPreset(*(getattr(PRESETS["smoke"], f) for f in fields))


def test_every_sad_kind_has_a_labelled_noise_matched_baseline():
    names = [k.name for k in memory.kinds(PRESETS["smoke"], "agw")]
    assert names == ["baseline", "λ=0.8", "λ=0.8, memory 5", "adaptive a=0.5, memory 5"]
    assert memory.control_label("λ=0.8") == "noise ≈ λ=0.8"


def test_adaptive_kinds_start_from_the_stated_lambda_not_zero():
    # issue 29, section 2: from 0 the rule left λ near 0 for two thirds of training
    for p in PRESETS.values():
        for domain in ("agw", "sam"):
            adaptive = [k for k in memory.kinds(p, domain) if k.adaptive]
            assert adaptive and all(k.lam == p.adaptive_start == 0.5 for k in adaptive)
            ceiling = p.agw_lam_max if domain == "agw" else p.sam_lam_max
            assert p.adaptive_start <= ceiling


def test_the_learning_sharks_speed_is_a_placeholder_said_so_in_the_report():
    from sadrl.experiments.memory.report import _judging_lines

    for p in PRESETS.values():
        assert p.learning_strength("sam") == (0.8,) == p.strength("sam")  # the lead shark's
        assert p.learning_strength("agw") == ()
        assert not p.learning_calibrated
    text = " ".join(_judging_lines(PRESETS["paper"]))
    assert "shark speed 0.8: NOT yet calibrated for the learning shark" in text
    calibrated = dataclasses.replace(PRESETS["paper"], learning_calibrated=True)
    assert "NOT yet" not in " ".join(_judging_lines(calibrated))
