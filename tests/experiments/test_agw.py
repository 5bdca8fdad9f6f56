"""The grid-world experiment: claims on fixtures with known answers, and the smoke preset."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import run_sadrl, stable_lines, without_models

from sadrl.errors import CorruptFileError, UnknownNameError
from sadrl.experiments import agw
from sadrl.experiments.agw import PRESETS, analyze, configs
from sadrl.runtime.executors import SerialExecutor

#: What a report writes besides the figures.
REPORT_FILES = ("report.md", "summary.csv")
#: What agw.finish caches for the report.
CACHES = (agw.RANDOM_FILE, agw.REFERENCE_FILE, "entropy_control_lam0.8.parquet")


def _fixture(success_of, deception_of, lams=(0.0, 0.4, 0.8, 1.0), seeds=(0, 1, 2), n=200):
    rng = np.random.default_rng(0)
    rows = []
    for lam in lams:
        for seed in seeds:
            for ep in range(n):
                dec = float(np.clip(deception_of(lam) + rng.normal(0, 0.05), 0, 1))
                rows.append(
                    {
                        "run_id": f"l{lam}s{seed}",
                        "lam": lam,
                        "seed": seed,
                        "episode": ep,
                        "success": bool(rng.random() < success_of(lam)),
                        "deception": dec,
                        "surrogate_accuracy": 1 - dec,
                        "length": 20,
                    }
                )
    return pd.DataFrame(rows)


def test_claims_supported_when_the_data_shows_them():
    # success stays high up to 0.8 then drops; deception rises with λ
    train = _fixture(lambda lam: 0.95 if lam <= 0.8 else 0.2, lambda lam: 0.1 + 0.6 * lam)
    result = analyze(train, train)
    verdicts = [c.supported for c in result["claims"]]
    assert verdicts == [True, True, True], [c.evidence for c in result["claims"]]


def test_claims_not_supported_when_lambda_changes_nothing():
    train = _fixture(lambda lam: 0.9, lambda lam: 0.3)
    verdicts = [c.supported for c in analyze(train, train)["claims"]]
    assert verdicts[0] is False and verdicts[2] is False


def test_paper_preset_is_the_papers_scale():
    paper = PRESETS["paper"]
    assert len(paper.lams) == 9 and len(paper.seeds) >= 5 and paper.episodes >= 3000
    cfgs = configs(paper)
    assert len(cfgs) == 45 and {c.algo for c in cfgs} == {"dqn"}
    assert cfgs[0].algo_kwargs["learning_rate"] == 1e-3
    assert cfgs[0].algo_kwargs["policy_kwargs"] == {"net_arch": [64, 64]}


def _updates_per_transition(config) -> float:
    kwargs = config.algo_kwargs
    return kwargs["gradient_steps"] / (kwargs["train_freq"] * config.n_envs)


def test_every_training_path_keeps_the_paper_paths_updates_per_transition():
    paper = configs(PRESETS["paper"])
    assert paper[0].n_envs == 1 and _updates_per_transition(paper[0]) == 0.25
    for name, path in agw.PATHS.items():
        preset = replace(PRESETS["paper"], path=name)
        cfgs = configs(preset)
        assert [(c.lam, c.seed) for c in cfgs] == [(c.lam, c.seed) for c in paper]
        assert {c.n_envs for c in cfgs} == {path.n_envs}
        assert _updates_per_transition(cfgs[0]) == 0.25, name
        frozen = cfgs[0].algo_kwargs.get("act_per_episode", False)
        assert frozen == name.endswith("-episode")
        # everything else is the paper path's DQN
        drop = ("train_freq", "gradient_steps", "act_per_episode")
        rest = {k: v for k, v in cfgs[0].algo_kwargs.items() if k not in drop}
        assert rest == {k: v for k, v in agw.DQN_KWARGS.items() if k not in drop}


def test_the_fast_preset_is_the_fast_config():
    fast = configs(PRESETS["paper-fast"])
    assert fast[0] == agw.fast_config(seed=0, lam=0.0, episodes=3000)


def test_an_unknown_training_path_is_a_named_error():
    with pytest.raises(UnknownNameError, match="fast-episode"):
        configs(replace(PRESETS["smoke"], path="warp"))


def test_reproduce_smoke(agw_smoke):
    out = agw_smoke
    report = (out / "report.md").read_text()
    for needle in ("## The paper's claims", "accuracy falls as λ rises", "Figure 4", "§4.3"):
        assert needle in report
    for fig in ("fig3_tradeoff.png", "fig4_categories.png", "fig5_paths.png"):
        assert (out / "figures" / fig).stat().st_size > 10_000
    summary = pd.read_csv(out / "summary.csv")
    assert sorted(summary["lam"]) == [0.0, 0.8, 1.0]
    # a second invocation resumes: nothing is retrained and the report is rewritten
    again = run_sadrl(
        "reproduce", "agw", "--preset", "smoke", "--out", str(out), "--no-progress", timeout=600
    )
    assert again.returncode == 0
    wrong = run_sadrl(
        "reproduce", "agw", "--preset", "quick", "--out", str(out), "--no-progress", timeout=60
    )
    assert wrong.returncode == 2 and "at preset smoke" in wrong.stderr


def _without_models(src: Path, dst: Path) -> Path:
    return without_models(src, dst, REPORT_FILES)


def test_report_reads_only(agw_smoke, tmp_path):
    # sadrl report on a folder without models gives the same report, table and figures
    copy = _without_models(agw_smoke, tmp_path / "agw")
    result = run_sadrl("report", str(copy), timeout=600)
    assert result.returncode == 0, result.stderr
    assert stable_lines(copy / "report.md") == stable_lines(agw_smoke / "report.md")
    for name in REPORT_FILES[1:]:
        assert (copy / name).read_text() == (agw_smoke / name).read_text(), name
    for fig in sorted((agw_smoke / "figures").iterdir()):
        assert (copy / "figures" / fig.name).read_bytes() == fig.read_bytes(), fig.name


def test_finish_again_runs_no_policy(agw_smoke, tmp_path):
    copy = _without_models(agw_smoke, tmp_path / "agw")
    before = {c: (copy / c).read_bytes() for c in CACHES}
    agw.finish(copy, PRESETS["smoke"], executor=SerialExecutor(), progress=False)
    assert {c: (copy / c).read_bytes() for c in CACHES} == before


def test_report_without_a_cache_asks_for_reproduce(agw_smoke, tmp_path):
    copy = _without_models(agw_smoke, tmp_path / "agw")
    (copy / agw.REFERENCE_FILE).unlink()
    result = run_sadrl("report", str(copy), timeout=600)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "references.parquet" in lines[0], result.stderr
    assert "sadrl reproduce" in lines[0]
    assert not (copy / agw.REFERENCE_FILE).exists() and not (copy / "report.md").exists()


@pytest.mark.parametrize("cache", CACHES)
def test_write_report_needs_every_cache(agw_smoke, tmp_path, cache):
    copy = _without_models(agw_smoke, tmp_path / "agw")
    (copy / cache).unlink()
    with pytest.raises(
        CorruptFileError, match="missing; finish the reproduction with sadrl reproduce"
    ):
        agw.write_report(copy, PRESETS["smoke"], 0.0, "sadrl reproduce agw")
    assert not (copy / cache).exists()


@pytest.mark.slow
def test_reproduce_quick_baseline_learns(tmp_path):
    from sadrl.reproduce import reproduce

    reproduce("agw", "quick", tmp_path, progress=False)
    summary = pd.read_csv(tmp_path / "summary.csv")
    assert summary.set_index("lam").loc[0.0, "success_eval"] > 0.8
