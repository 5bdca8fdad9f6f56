"""The memory study's runs: where each lives and what it trains with."""

from __future__ import annotations

from sadrl.experiments import collapse, memory, sam
from sadrl.experiments.memory import PRESETS
from sadrl.experiments.memory.compute import _folder
from sadrl.training.run import run_name


def test_memory_zero_runs_are_the_domain_reproductions_runs(tmp_path):
    p = PRESETS["paper"]
    additive = next(v for v in collapse.VARIANTS if v.name == "additive")
    c = memory.config("agw", memory.Kind("λ=0.5", 0.5), 3, p, tmp_path)
    assert run_name(c) == run_name(collapse.variant_config(additive, 0.5, 3, p.agw_episodes))
    assert _folder(tmp_path, "agw", c) == tmp_path / "agw-variants" / "additive"
    s = memory.config("sam", memory.Kind("λ=0.5", 0.5), 1, p, tmp_path)
    mine = [x for x in sam.configs(sam.PRESETS["paper"], tmp_path / "sam") if x.lam == 0.5]
    assert run_name(s) in {run_name(x) for x in mine}
    assert _folder(tmp_path, "sam", s) == tmp_path / "sam"


def test_memory_and_adaptive_kinds_carry_their_settings(tmp_path):
    p = PRESETS["paper"]
    m = memory.config("agw", memory.Kind("m", 1.0, 100), 0, p, tmp_path)
    assert (m.memory, m.memory_pairs, m.target_accuracy, m.lam) == (100, p.memory_pairs, None, 1.0)
    a = memory.config("sam", memory.Kind("a", 0.0, 20, 0.55), 0, p, tmp_path)
    assert (a.memory, a.target_accuracy, a.lam_lr, a.lam_max) == (20, 0.55, p.lam_lr, 0.75)
    assert _folder(tmp_path, "sam", a) == tmp_path
    names = {run_name(c) for c in memory.configs(p, tmp_path)}
    assert len(names) == len(memory.configs(p, tmp_path))  # every agent its own run


def test_each_sad_agent_has_one_noise_matched_baseline_of_its_seed(tmp_path):
    p = PRESETS["smoke"]
    tasks = memory.control_tasks(tmp_path, p)
    sad = [k for d in ("agw", "sam") for k in memory.kinds(p, d) if k.name != memory.BASELINE]
    assert len(tasks) == len(sad) * 2  # two seeds per domain
    assert all(t.base_run != t.sad_run and "controls" in t.stem for t in tasks)


def test_sam_agents_play_the_learning_shark_at_its_speed(tmp_path):
    p = PRESETS["smoke"]
    tasks = memory.agent_tasks(tmp_path, p)
    assert {t.learn for t in tasks if t.domain == "sam"} == {p.learning_strength("sam")}
    assert {t.learn for t in tasks if t.domain == "agw"} == {()}
