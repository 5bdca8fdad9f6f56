"""The Sharks and Minnows experiment: claims on fixtures, ellipses, and the smoke preset."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from sadrl.analysis.figures import covariance_ellipse, win_deception_figure
from sadrl.experiments.sam import (
    PRESETS,
    analyze,
    configs,
    noise_tables,
    outcome_shares,
    paired_vs_baseline,
)


def _evals(win_of, dec_of, lams=(0.0, 0.25, 0.5, 0.75), seeds=(0, 1, 2), ckpts=4, n=100):
    rng = np.random.default_rng(0)
    rows = []
    for lam in lams:
        for seed in seeds:
            for ck in range(1, ckpts + 1):
                for _ in range(n):
                    u = rng.random()
                    outcome = 1.0 if u < win_of(lam) else (-1.0 if u < 0.95 else 0.0)
                    rows.append(
                        {
                            "run_id": f"l{lam}s{seed}",
                            "lam": lam,
                            "seed": seed,
                            "checkpoint": ck,
                            "task_outcome": outcome,
                            "deception": float(np.clip(dec_of(lam) + rng.normal(0, 0.03), 0, 1)),
                        }
                    )
    return pd.DataFrame(rows)


def test_outcome_shares_add_up():
    shares = outcome_shares(_evals(lambda lam: 0.5, lambda lam: 0.3))
    assert np.allclose(shares[["win", "survive", "death"]].sum(axis=1), 1.0)
    assert len(shares) == 4 * 3 * 4


def test_claims_supported_when_lambda_half_is_best():
    # λ = 0.5 wins most and is deceptive; every SAD agent is more deceptive than λ = 0
    # (non-inferior win rates need enough seeds and episodes to show it)
    win = {0.0: 0.6, 0.25: 0.62, 0.5: 0.75, 0.75: 0.62}
    dec = {0.0: 0.3, 0.25: 0.45, 0.5: 0.6, 0.75: 0.7}
    result = analyze(_evals(win.get, dec.get, seeds=range(5), n=400))
    assert [c.supported for c in result["claims"]] == [True, True], result["claims"]


def test_claims_not_supported_when_sad_agents_lose_the_task():
    win = {0.0: 0.8, 0.25: 0.5, 0.5: 0.3, 0.75: 0.1}
    dec = {0.0: 0.3, 0.25: 0.5, 0.5: 0.6, 0.75: 0.7}
    claims = analyze(_evals(win.get, dec.get))["claims"]
    assert [c.supported for c in claims] == [False, False]


def test_covariance_ellipse_axes():
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.normal(0, 2.0, 5000), rng.normal(0, 0.5, 5000)])
    width, height, angle = covariance_ellipse(pts, 1)
    assert width == pytest.approx(4.0, rel=0.05) and height == pytest.approx(1.0, rel=0.05)
    assert abs(abs(angle) % 180) == pytest.approx(0, abs=3) or abs(angle) == pytest.approx(
        180, abs=3
    )
    fig = win_deception_figure(outcome_shares(_evals(lambda lam: 0.5, lambda lam: 0.4)), (0.5, 0.4))
    assert len(fig.axes[0].patches) == 4 * 3  # three ellipses per λ


def test_paper_preset_is_the_papers_scale(tmp_path):
    paper = PRESETS["paper"]
    assert paper.lams == (0.0, 0.25, 0.5, 0.75) and len(paper.seeds) >= 3
    assert paper.episodes >= 5000 and paper.checkpoints == 7 and paper.eval_episodes == 300
    cfgs = configs(paper, tmp_path)
    assert len(cfgs) == 4 * 5 and paper.seeds == (0, 1, 2, 3, 4)
    assert all(c.init_model.endswith(f"seed{c.seed}/model.zip") for c in cfgs)
    assert cfgs[0].algo_kwargs["clip_range"] == 0.2 and cfgs[0].algo_kwargs["learning_rate"] == 3e-4


def test_reproduce_smoke(sam_smoke):
    out = sam_smoke
    report = (out / "report.md").read_text()
    needles = ("## The paper's claims", "straight-line minnow", "## Curriculum", "§4.3")
    needles += ("## Structure or noise?", "Policy std", "Policy-std-matched control", "paired")
    for needle in needles:
        assert needle in report
    for fig in ("fig6_baseline.png", "fig6_lam0.5.png", "fig7_win_deception.png"):
        assert (out / "figures" / fig).stat().st_size > 10_000
    points = pd.read_csv(out / "checkpoints.csv")
    assert sorted(points["checkpoint"].unique()) == [1, 2] and len(points) == 2 * 2 * 2
    for name in ("policy_std.csv", "paired.csv", "std_control.parquet"):
        assert (out / name).is_file()
    std = pd.read_csv(out / "policy_std.csv")
    assert {"std_0", "std_1"} <= set(std.columns) and (std[["std_0", "std_1"]] > 0).all().all()


def test_paired_test_sees_a_shift_that_seed_offsets_hide_from_welch():
    # every seed has its own level (shared by its λ runs); λ = 0.5 adds 0.02 on every seed
    rows = []
    for seed, level in enumerate([0.2, 0.4, 0.6, 0.3, 0.5]):
        for lam, shift in ((0.0, 0.0), (0.5, 0.02 + 0.001 * seed)):
            rows.append({"seed": seed, "lam": lam, "checkpoint": 7, "deception": level + shift})
    paired = paired_vs_baseline(pd.DataFrame(rows), "deception").iloc[0]
    assert paired["difference"] == pytest.approx(0.022)
    assert paired["p_paired"] < 1e-4 and paired["p_welch"] > 0.8
    assert paired["lo"] > 0 and paired["n_pairs"] == 5


def test_noise_tables_pair_the_two_evaluations_by_seed():
    sampled = _evals(lambda lam: 0.8, lambda lam: 0.3 + 0.2 * lam)
    det = _evals(lambda lam: 0.9, lambda lam: 0.2 + 0.1 * lam)
    std = pd.DataFrame(
        [
            {"lam": lam, "seed": s, "checkpoint": 4, "std_0": 0.5 + lam, "std_1": 0.4}
            for lam in (0.0, 0.5)
            for s in range(3)
        ]
    )
    tables = noise_tables(sampled, det, std, 100)
    row = tables["compare"].set_index("lam").loc[0.5]
    mean, _, hi = row["deception_det_minus_sampled"]
    assert mean == pytest.approx(-0.15, abs=0.01) and hi < 0  # 0.25 - 0.40
    assert 0 <= row["win_sampled"][1] <= row["win_sampled"][2] <= 1
    vs = tables["vs_baseline"]
    assert set(vs["way"]) == {"sampled", "deterministic"}
    assert tables["std"].set_index("lam").loc[0.5, "std_0"] == pytest.approx(1.0)
