"""The memory study's smoke reproduction, on copies of the domain reproductions."""

from __future__ import annotations

import shutil

import numpy as np
import pandas as pd
from conftest import run_sadrl

from sadrl.experiments import memory
from sadrl.experiments.memory import PRESETS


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
