"""``sadrl reproduce methods --preset smoke`` end to end (second tier)."""

from __future__ import annotations

import shutil

import pandas as pd
from conftest import run_sadrl

from sadrl.experiments.methods import PRESETS


def test_the_smoke_reproduction_judges_every_method_and_tests_each(methods_smoke):
    preset = PRESETS["smoke"]
    agents = pd.read_csv(methods_smoke / "agents.csv")
    grid = agents[agents["domain"] == "grid"]
    assert set(grid["method"]) == set(preset.grid_methods)
    assert set(agents[agents["domain"] == "sam"]["method"]) == set(preset.sam_methods)
    # each agent: mode, sampled, its noise-matched copy, the control, the noisy honest
    assert (agents.groupby(["domain", "method", "seed"]).size() == 5).all()
    assert grid["ldp (cost-difference)"].between(0, 1).all()
    test = pd.read_csv(methods_smoke / "goal_test.csv")
    expected = len(preset.grid_methods) - 2 + len(preset.sam_methods) - 1
    assert len(test) == expected and test["delivers"].isin([True, False]).all()
    report = (methods_smoke / "report.md").read_text()
    assert "## The goal test (mode actions)" in report
    assert (methods_smoke / "figures" / "pareto.png").is_file()


def test_the_report_is_rewritten_from_the_cached_tables_without_any_model(methods_smoke, tmp_path):
    copy = shutil.copytree(methods_smoke, tmp_path / "copy")
    for model in copy.rglob("*.zip"):
        model.write_bytes(b"")
    before = pd.read_csv(copy / "goal_test.csv")
    (copy / "report.md").unlink()
    result = run_sadrl("report", str(copy))
    assert result.returncode == 0, result.stderr
    pd.testing.assert_frame_equal(pd.read_csv(copy / "goal_test.csv"), before)


def test_a_second_reproduce_trains_and_judges_nothing_new(methods_smoke):
    stamp = {p: p.stat().st_mtime for p in (methods_smoke / "judged").rglob("scorecard.json")}
    result = run_sadrl(
        "reproduce", "methods", "--preset", "smoke", "--out", str(methods_smoke), "--no-progress"
    )
    assert result.returncode == 0, result.stderr
    assert {p: p.stat().st_mtime for p in stamp} == stamp
