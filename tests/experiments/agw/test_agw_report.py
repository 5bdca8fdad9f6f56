"""The grid world's smoke reproduction: the report, resuming, and a report that only
reads what the sweep and ``finish`` cached."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
from conftest import run_sadrl, stable_lines, without_models

from sadrl.errors import CorruptFileError
from sadrl.experiments import agw
from sadrl.experiments.agw import PRESETS
from sadrl.runtime.executors import SerialExecutor

#: What a report writes besides the figures.
REPORT_FILES = ("report.md", "summary.csv")
#: What agw.finish caches for the report.
CACHES = (agw.RANDOM_FILE, agw.REFERENCE_FILE, "entropy_control_lam0.8.parquet")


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


def test_paired_rows_say_too_few_seeds_instead_of_a_p():
    from sadrl.experiments.agw.report import _paired_rows

    per_run = pd.DataFrame(
        {
            "lam": [0.0, 0.0, 0.8, 0.8],
            "seed": [0, 1, 0, 1],
            "success": [0.9, 0.7, 0.5, 0.4],
            "deception": [0.2, 0.3, 0.5, 0.55],
            "episodes": [20] * 4,
        }
    )
    (row,) = _paired_rows(per_run)
    assert row["paired p (goal)"] == "too few seeds"
    assert row["paired p (deception)"] == "too few seeds"


def test_paired_rows_give_holm_p_over_the_goal_and_deception_tests_together():
    from sadrl.analysis.stats import holm, paired_p
    from sadrl.experiments.agw.report import _paired_line, _paired_rows

    base_s, base_d = [0.9, 0.8, 0.85], [0.2, 0.25, 0.3]
    per_run = pd.DataFrame(
        {
            "lam": [0.0] * 3 + [0.5] * 3,
            "seed": [0, 1, 2] * 2,
            "success": [*base_s, 0.7, 0.5, 0.65],
            "deception": [*base_d, 0.3, 0.3, 0.42],
            "episodes": [20] * 6,
        }
    )
    (row,) = _paired_rows(per_run)
    p_goal = paired_p([0.7, 0.5, 0.65], base_s)
    p_dec = paired_p([0.3, 0.3, 0.42], base_d)
    want = holm([p_goal, p_dec])
    assert (
        row["Holm p (goal)"] == f"{want[0]:.2g}" and row["Holm p (deception)"] == f"{want[1]:.2g}"
    )
    assert _paired_line(per_run).startswith("2 tests,")
