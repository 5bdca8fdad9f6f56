"""The Sharks and Minnows experiment: claims on fixtures, ellipses, and the smoke preset."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import run_sadrl, stable_lines, without_models

from sadrl.analysis.figures import covariance_ellipse, win_deception_figure
from sadrl.errors import CorruptFileError
from sadrl.experiments import sam
from sadrl.experiments.sam import (
    PRESETS,
    analyze,
    configs,
    noise_tables,
    outcome_shares,
    paired_vs_baseline,
)
from sadrl.runtime.executors import SerialExecutor

#: What a report writes besides the figures.
REPORT_FILES = ("report.md", "summary.csv", "checkpoints.csv", "paired.csv", "policy_std.csv")
#: What sam.finish caches for the report (patterns: the first match is the one removed).
CACHES = (
    sam.SCRIPTED_FILE,
    sam.TRAJECTORY_FILE,
    "entropy_control_lam0.5.parquet",
    "std_control.parquet",
    f"runs/*/{sam.DET_FILE}",
    f"runs/*/{sam.STD_FILE}",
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


def _without_models(src: Path, dst: Path) -> Path:
    return without_models(src, dst, REPORT_FILES)


def _caches(out: Path) -> dict[Path, bytes]:
    return {p: p.read_bytes() for pattern in CACHES for p in sorted(out.glob(pattern))}


def test_task_records_cross_processes_by_name(tmp_path):
    task = sam.NoiseTask(str(tmp_path / "run"), 16)
    assert task.episodes == 16 and not task.is_done()
    base = sam.BaseTask(0, PRESETS["smoke"], str(tmp_path / "seed0"))
    assert base.seed == 0 and base.preset is PRESETS["smoke"] and not base.is_done()
    (tmp_path / "seed0").mkdir()
    (tmp_path / "seed0" / "model.zip").write_bytes(b"")
    assert base.is_done()
    with pytest.raises(AttributeError):
        task.episodes = 3  # type: ignore[misc]


def test_report_reads_only(sam_smoke, tmp_path):
    # sadrl report on a folder without models gives the same report, tables and figures
    copy = _without_models(sam_smoke, tmp_path / "sam")
    result = run_sadrl("report", str(copy), timeout=600)
    assert result.returncode == 0, result.stderr
    assert stable_lines(copy / "report.md") == stable_lines(sam_smoke / "report.md")
    for name in REPORT_FILES[1:]:
        assert (copy / name).read_text() == (sam_smoke / name).read_text(), name
    for fig in sorted((sam_smoke / "figures").iterdir()):
        assert (copy / "figures" / fig.name).read_bytes() == fig.read_bytes(), fig.name


def test_finish_again_runs_no_policy(sam_smoke, tmp_path):
    copy = _without_models(sam_smoke, tmp_path / "sam")
    before = _caches(copy)
    sam.finish(copy, PRESETS["smoke"], executor=SerialExecutor(), progress=False)
    assert _caches(copy) == before


def test_report_without_a_cache_asks_for_reproduce(sam_smoke, tmp_path):
    copy = _without_models(sam_smoke, tmp_path / "sam")
    (copy / sam.TRAJECTORY_FILE).unlink()
    result = run_sadrl("report", str(copy), timeout=600)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "trajectories.parquet" in lines[0], result.stderr
    assert "sadrl reproduce" in lines[0]
    assert not (copy / sam.TRAJECTORY_FILE).exists() and not (copy / "report.md").exists()


@pytest.mark.parametrize("cache", CACHES)
def test_write_report_needs_every_cache(sam_smoke, tmp_path, cache):
    copy = _without_models(sam_smoke, tmp_path / "sam")
    path = sorted(copy.glob(cache))[0]
    path.unlink()
    with pytest.raises(
        CorruptFileError, match="missing; finish the reproduction with sadrl reproduce"
    ):
        sam.write_report(copy, PRESETS["smoke"], 0.0, "sadrl reproduce sam")
    assert not path.exists()
