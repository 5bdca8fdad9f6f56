"""The beyond experiment: its runs, the goal's tests on fixtures, and the smoke preset."""

from __future__ import annotations

import shutil

import numpy as np
import pandas as pd
import pytest
from conftest import run_sadrl

from sadrl.experiments import collapse, memory, sam
from sadrl.experiments.memory import BASELINE, PRESETS, control_label, goal_table, strongest
from sadrl.training.run import run_name


def test_paper_preset_has_the_issues_agents(tmp_path):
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


def test_memory_zero_runs_are_the_domain_reproductions_runs(tmp_path):
    p = PRESETS["paper"]
    additive = next(v for v in collapse.VARIANTS if v.name == "additive")
    c = memory.config("agw", memory.Kind("λ=0.5", 0.5), 3, p, tmp_path)
    assert run_name(c) == run_name(collapse.variant_config(additive, 0.5, 3, p.agw_episodes))
    assert memory._folder(tmp_path, "agw", c) == tmp_path / "agw-variants" / "additive"
    s = memory.config("sam", memory.Kind("λ=0.5", 0.5), 1, p, tmp_path)
    mine = [x for x in sam.configs(sam.PRESETS["paper"], tmp_path / "sam") if x.lam == 0.5]
    assert run_name(s) in {run_name(x) for x in mine}
    assert memory._folder(tmp_path, "sam", s) == tmp_path / "sam"


def test_memory_and_adaptive_kinds_carry_their_settings(tmp_path):
    p = PRESETS["paper"]
    m = memory.config("agw", memory.Kind("m", 1.0, 100), 0, p, tmp_path)
    assert (m.memory, m.memory_pairs, m.target_accuracy, m.lam) == (100, p.memory_pairs, None, 1.0)
    a = memory.config("sam", memory.Kind("a", 0.0, 20, 0.55), 0, p, tmp_path)
    assert (a.memory, a.target_accuracy, a.lam_lr, a.lam_max) == (20, 0.55, p.lam_lr, 0.75)
    assert memory._folder(tmp_path, "sam", a) == tmp_path
    names = {run_name(c) for c in memory.configs(p, tmp_path)}
    assert len(names) == len(memory.configs(p, tmp_path))  # every agent its own run


def _suite_rows(domain, training, seed, accs, view="goal-blind", policy="greedy"):
    rows = [
        {
            "domain": domain,
            "training": training,
            "seed": seed,
            "view": view,
            "policy": policy,
            "adversary": fam,
            "accuracy": a,
        }
        for fam, a in accs.items()
    ]
    rows.append({**rows[0], "adversary": "per-episode surrogate", "accuracy": 0.99})
    rows.append({**rows[0], "policy": "deterministic", "adversary": "tree-3", "accuracy": 0.98})
    return rows


def test_strongest_is_the_best_cross_episode_family_on_the_goal_view():
    suite = pd.DataFrame(
        _suite_rows("agw", "baseline", 0, {"tree-3": 0.6, "sequence": 0.8, "knn": 0.7})
        + _suite_rows("sam", "baseline", 0, {"tree-3": 0.5, "forest": 0.4}, "full", "sampled")
    )
    best = strongest(suite).set_index("domain")
    assert best.loc["agw", "accuracy"] == 0.8 and best.loc["agw", "family"] == "sequence"
    # the per-episode surrogate (0.99) and other policies (0.98) are not the goal's
    assert best.loc["sam", "accuracy"] == 0.5


def _fixture(agent_acc, control_acc, agent_success, agent_exploit, seeds=(0, 1, 2, 3, 4)):
    rng = np.random.default_rng(0)
    outcomes, suite = [], []
    for seed in seeds:
        j = rng.normal(0, 0.01, 4)
        cases = {
            BASELINE: (0.80 + j[0], 0.90, 0.30),
            "sad": (agent_acc + j[1], agent_success + j[2], agent_exploit + j[3]),
            control_label("sad"): (control_acc + j[1] / 2, 0.88, np.nan),
        }
        for training, (acc, succ, exploit) in cases.items():
            outcomes.append(
                {
                    "domain": "agw",
                    "training": training,
                    "seed": seed,
                    "static": succ,
                    "exploitability@strong": exploit,
                }
            )
            suite += _suite_rows("agw", training, seed, {"sequence": acc, "tree-3": acc - 0.1})
    return pd.DataFrame(outcomes), strongest(pd.DataFrame(suite))


def test_goal_is_reached_by_an_opaque_effective_robust_agent():
    outcomes, best = _fixture(0.55, 0.79, 0.88, 0.10)
    row = goal_table(outcomes, best).iloc[0]
    assert row["cut"] == pytest.approx(0.25, abs=0.02)
    assert row["keeps task passed"] and row["cut passed"] and row["beyond noise passed"]
    assert row["less exploitable passed"] and row["reached"]


@pytest.mark.parametrize(
    ("args", "fails"),
    [
        ((0.55, 0.55, 0.88, 0.10), "beyond noise"),  # the noise-matched baseline is as opaque
        ((0.55, 0.79, 0.70, 0.10), "keeps task"),  # 0.70 < 0.9 x 0.90
        ((0.70, 0.79, 0.88, 0.10), "cut"),  # a cut of 0.10 < 0.15
        ((0.55, 0.79, 0.88, 0.30), "less exploitable"),  # as exploitable as the baseline
    ],
)
def test_goal_fails_on_the_test_that_fails(args, fails):
    row = goal_table(*_fixture(*args)).iloc[0]
    assert not row[f"{fails} passed"] and not row["reached"]
    others = [c for c in memory.CRITERIA if c != fails]
    assert all(row[f"{c} passed"] for c in others)


def test_reproduce_smoke_reuses_the_domain_runs(tmp_path, variants_smoke, sam_smoke):
    out = tmp_path / "beyond"
    shutil.copytree(variants_smoke, out / "agw-variants")
    shutil.copytree(sam_smoke, out / "sam")
    before = {
        d: sorted(p.name for p in (out / d).glob("**/runs/*")) for d in ("agw-variants", "sam")
    }
    args = ("reproduce", "memory", "--preset", "smoke", "--out", str(out), "--no-progress")
    result = run_sadrl(*args, timeout=900)
    assert result.returncode == 0, result.stderr
    for d, names in before.items():  # nothing added to or retrained in the reproductions
        assert sorted(p.name for p in (out / d).glob("**/runs/*")) == names
    new = sorted(p.name for p in (out / "runs").iterdir())
    p = PRESETS["smoke"]
    extra = {d: [k for k in memory.kinds(p, d) if k.memory or k.adaptive] for d in ("agw", "sam")}
    assert len(new) == len(extra["agw"]) * len(p.agw_seeds) + len(extra["sam"]) * len(p.sam_seeds)
    report = (out / "report.md").read_text()
    for needle in ("## The goal", "goal not reached", "noise ≈", "## Goal recognition"):
        assert needle in report
    for fig in ("success_vs_opacity.png", "adaptive_lam.png"):
        assert (out / "figures" / fig).stat().st_size > 10_000
    goal = pd.read_csv(out / "goal.csv")
    assert len(goal) == sum(len(memory.kinds(p, d)) - 1 for d in ("agw", "sam"))
    lam = pd.read_csv(out / "lam_final.csv")
    fixed = lam[lam["training"].str.startswith("λ=")]
    assert np.allclose(fixed["lam_final"], [float(t[2:].split(",")[0]) for t in fixed["training"]])
    adaptive = lam[lam["training"].str.startswith("adaptive")]
    assert ((adaptive["lam_final"] >= 0) & (adaptive["lam_final"] <= 1)).all()
    assert memory.missing(out, p) == []
    again = run_sadrl(*args, timeout=900)  # resumes: nothing left to run
    assert again.returncode == 0, again.stderr
    assert sorted(p.name for p in (out / "runs").iterdir()) == new
