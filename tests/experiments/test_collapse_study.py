"""The grid-world collapse study: variant configs, reference returns, the smoke run."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest

import sadrl  # noqa: F401  (registers the environments)
from sadrl.experiments import collapse as av
from sadrl.experiments.agw import FAST_DQN_KWARGS


def test_each_variant_changes_one_thing():
    base = av.variant_config(av.VARIANTS[0], 0.8, 1, 3000)
    assert base.vec_env == "native" and base.algo_kwargs == FAST_DQN_KWARGS
    changed = {}
    for v in av.VARIANTS[1:]:
        c = av.variant_config(v, 0.8, 1, 3000)
        diff = {k for k, val in c.to_dict().items() if val != base.to_dict()[k]}
        changed[v.name] = diff
    assert changed["additive"] == changed["task-timed"] == {"reward"}
    assert changed["eps-0.2"] == changed["timeout-terminal"] == {"algo_kwargs"}
    assert changed["no-time"] == {"env_kwargs"}
    assert changed["ppo"] == {"algo", "algo_kwargs"}
    assert changed["budget-2x"] == {"episodes", "timesteps", "algo_kwargs"}
    two = av.variant_config(av._BY_NAME["budget-2x"], 0.8, 1, 3000)
    # ε decays over the same number of steps as in the committed set-up
    assert two.episodes == 6000
    assert (
        two.algo_kwargs["exploration_fraction"] * two.timesteps
        == FAST_DQN_KWARGS["exploration_fraction"] * base.timesteps
    )


def test_reference_returns_match_a_hand_computed_stall_and_greedy_path():
    # an open grid (no observer): the greedy path takes exactly the Manhattan distance d,
    # so at λ = 0 equation 1 pays H - d; the stall never moves, times out at H with
    # A = 1 (one action), so equation 1 pays 0 at every λ and task-timed pays -100 λ
    frame = av.reference_episodes(12, env_kwargs={"observer_p": 0.0})
    env = gym.make("sadrl/AdversarialGridWorld-v0")
    distances = []
    for k in range(12):
        env.reset(seed=1_000_000 + k)
        gx, gy = env.unwrapped.goal
        distances.append(gx + gy)
    table = av.reference_returns((0.0, 0.5, 1.0), frame=frame).set_index(["policy", "lam"])
    greedy = table.loc[("greedy path", 0.0)]
    assert greedy["goal_rate"] == 1.0
    assert greedy["return"] == pytest.approx(100 - np.mean(distances))
    for lam in (0.0, 0.5, 1.0):
        stall = table.loc[("stall", lam)]
        assert stall["goal_rate"] == 0.0 and stall["accuracy"] == 1.0
        assert stall["return"] == 0.0
    timed = av.reference_returns((0.5,), reward="task-timed", frame=frame).set_index("policy")
    assert timed.loc["stall", "return"] == pytest.approx(-50.0)
    assert table["goal_rate_lo"].min() >= 0.0 and table["goal_rate_hi"].max() <= 1.0


def test_collapse_table_pairs_by_seed():
    models = pd.DataFrame(
        {
            "variant": ["paper"] * 4 + ["ppo"] * 4,
            "lam": [0.8, 0.8, 1.0, 1.0] * 2,
            "seed": [0, 1, 0, 1] * 2,
            "success": [0.1, 0.0, 0.1, 0.0, 0.7, 0.6, 0.5, 0.6],
        }
    )
    table = av.collapse_table(models, 100).set_index("variant")
    assert table.loc["paper", "goal_rate_high_lam"] == pytest.approx(0.05)
    assert table.loc["paper", "collapses"] and not table.loc["ppo", "collapses"]
    # per seed: paper 0.1, 0.0; ppo 0.6, 0.6 -> differences 0.5, 0.6
    assert table.loc["ppo", "diff_vs_paper"] == pytest.approx(0.55)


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


def test_explanations_follow_the_collapse_table():
    collapse = pd.DataFrame(
        {
            "variant": ["paper", "task-timed", "ppo", "budget-2x"],
            "collapses": [True, False, False, True],
            "diff_lo": [np.nan, 0.3, -0.2, -0.1],
        }
    )
    text = av.explanations(collapse)
    assert "bootstraps through it* — supported: task-timed fixes" in text
    # PPO keeps its agents effective but not surely better than paper: not a fix
    assert "cannot find play that is both unpredictable and goal-reaching* — not supported" in text
    assert "too little training* — not supported" in text
