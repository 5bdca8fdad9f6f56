"""The opponents study's smoke reproduction, on the domains' smoke runs (second tier)."""

from __future__ import annotations

import json
import shutil

import pandas as pd
from conftest import run_sadrl


def test_reproduce_smoke_reuses_the_domain_runs(tmp_path, agw_smoke, sam_smoke):
    out = tmp_path / "adv"
    shutil.copytree(agw_smoke, out / "agw")
    shutil.copytree(sam_smoke, out / "sam")
    trained = sorted(p.name for p in (out / "agw" / "runs").iterdir())
    result = run_sadrl(
        "reproduce",
        "opponents",
        "--preset",
        "smoke",
        "--out",
        str(out),
        "--no-progress",
        timeout=900,
    )
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in (out / "agw" / "runs").iterdir()) == trained  # not retrained
    report = (out / "report.md").read_text()
    for needle in ("## The adversary suite", "## Exploitability", "Less exploitable?", "sequence"):
        assert needle in report
    for needle in ("## Goal recognition", "goal-blind view", "deterministic actions", "rolls"):
        assert needle in report
    figures = ["suite_agw_goal-blind_greedy.png", "suite_agw_full_greedy.png"]
    figures += ["suite_sam_full_sampled.png", "suite_sam_full_deterministic.png"]
    figures += ["exploitability.png", "goal_recognition.png", "horizons.png"]
    for fig in figures:
        assert (out / "figures" / fig).stat().st_size > 10_000
    suite = pd.read_csv(out / "suite_summary.csv")
    assert {"static", "learning"} == set(suite["training"])
    assert set(suite["adversary"]) >= {"tree-3", "tree-7", "tree-full", "knn", "mlp", "sequence"}
    assert ((suite["accuracy"] >= 0) & (suite["accuracy"] <= 1)).all()
    views = set(zip(suite["domain"], suite["view"], suite["policy"], strict=True))
    assert {("agw", "goal-blind", "greedy"), ("agw", "full", "greedy")} <= views
    assert {("sam", "full", "sampled"), ("sam", "full", "deterministic")} <= views
    exploit = pd.read_csv(out / "exploitability.csv")
    measures = {"static", "learning", "exploitability", "model_gain", "lead"}
    measures |= {"static@strong", "learning@strong", "random@strong", "exploitability@strong"}
    measures |= {"lead@h10", "rollout@h10", "model gain@h10", "model gain@strong"}
    measures |= {"static@learn", "learning@learn", "exploitability@calibrated"}
    assert measures <= set(exploit["measure"])
    assert set(exploit.loc[exploit["measure"] == "lead", "domain"]) == {"sam"}
    assert set(exploit.loc[exploit["measure"] == "static@strong", "domain"]) == {"agw"}
    assert set(exploit.loc[exploit["measure"] == "learning@learn", "domain"]) == {"sam"}
    assert "exploitability@calibrated" in report and "sits at its ceiling" in report
    calibration = json.loads((out / "calibration.json").read_text())
    assert tuple(calibration["agw"]["level"]) in {(0.15, 1), (1.0, 1)}
    assert calibration["sam"]["level"][0] in {0.7, 1.0}
    assert calibration["sam_learning"]["level"][0] in {0.7, 1.0}
    assert "nearest 0.5" in calibration["sam_learning"]["rule"]
