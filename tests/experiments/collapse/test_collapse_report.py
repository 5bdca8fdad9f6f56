"""The collapse study's smoke reproduction: every table and the report."""

from __future__ import annotations

import pandas as pd

from sadrl.experiments import collapse as av


def test_smoke_reproduction_writes_every_table_and_a_report(variants_smoke):
    out = variants_smoke
    text = (out / "report.md").read_text()
    for heading in ("Reference returns", "Per variant and λ", "Does the collapse go away?"):
        assert heading in text
    summary = pd.read_csv(out / "summary.csv")
    assert set(summary["variant"]) == {v.name for v in av.VARIANTS}
    assert summary["n_seeds"].eq(2).all()
    for col in ("success", "deception", "opponent_goal-blind"):
        assert summary[f"{col}_lo"].dropna().ge(0).all()
        assert summary[f"{col}_hi"].dropna().le(1).all()
    suite = pd.read_csv(next((out / "ppo" / "runs").iterdir()) / av.SUITE_FILE)
    assert set(suite["view"]) == set(av.VIEWS)
    assert (out / "figures" / "goal_vs_deception.png").stat().st_size > 0
    # the equation-1 return of a paper-reward agent is its own training reward
    per_model = pd.read_csv(out / "per_model.csv")
    assert per_model["eq1_return"].notna().all()
    paper_reward = per_model[per_model["variant"].isin(["paper", "ppo", "budget-2x"])]
    assert (paper_reward["eq1_return"] == paper_reward["own_return"]).all()
    timed = per_model[(per_model["variant"] == "task-timed") & (per_model["lam"] > 0)]
    assert (timed["eq1_return"] != timed["own_return"]).any()
    own = pd.read_csv(out / "own_reward.csv")
    assert set(own["reward"]) == {"paper", "additive", "task-timed"}
