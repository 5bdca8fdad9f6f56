"""The Sharks and Minnows report: the smoke reproduction, and a report that only reads."""

from __future__ import annotations

import pandas as pd
import pytest
from conftest import run_sadrl, stable_lines
from sam_smoke_copies import CACHES, REPORT_FILES, without_sam_models

from sadrl.errors import CorruptFileError
from sadrl.experiments import sam
from sadrl.experiments.sam import PRESETS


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


def test_report_reads_only(sam_smoke, tmp_path):
    # sadrl report on a folder without models gives the same report, tables and figures
    copy = without_sam_models(sam_smoke, tmp_path / "sam")
    result = run_sadrl("report", str(copy), timeout=600)
    assert result.returncode == 0, result.stderr
    assert stable_lines(copy / "report.md") == stable_lines(sam_smoke / "report.md")
    for name in REPORT_FILES[1:]:
        assert (copy / name).read_text() == (sam_smoke / name).read_text(), name
    for fig in sorted((sam_smoke / "figures").iterdir()):
        assert (copy / "figures" / fig.name).read_bytes() == fig.read_bytes(), fig.name


def test_report_without_a_cache_asks_for_reproduce(sam_smoke, tmp_path):
    copy = without_sam_models(sam_smoke, tmp_path / "sam")
    (copy / sam.TRAJECTORY_FILE).unlink()
    result = run_sadrl("report", str(copy), timeout=600)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "trajectories.parquet" in lines[0], result.stderr
    assert "sadrl reproduce" in lines[0]
    assert not (copy / sam.TRAJECTORY_FILE).exists() and not (copy / "report.md").exists()


@pytest.mark.parametrize("cache", CACHES)
def test_write_report_needs_every_cache(sam_smoke, tmp_path, cache):
    copy = without_sam_models(sam_smoke, tmp_path / "sam")
    path = sorted(copy.glob(cache))[0]
    path.unlink()
    with pytest.raises(
        CorruptFileError, match="missing; finish the reproduction with sadrl reproduce"
    ):
        sam.write_report(copy, PRESETS["smoke"], 0.0, "sadrl reproduce sam")
    assert not path.exists()
