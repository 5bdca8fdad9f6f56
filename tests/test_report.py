"""The reports' building blocks: p values, claims and their verdicts, the machine line
read from reproduce.json, and the note on a report over an incomplete run set."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sadrl.errors import SadrlError
from sadrl.experiments.base import Experiment
from sadrl.report import Claim, claims_table, combine, fmt_ci, fmt_p, machine_line, p_phrase


def test_fmt_p_two_digits_and_a_dash_for_none():
    assert fmt_p(0.012345) == "0.012"
    assert fmt_p(np.nan) == "—"
    assert fmt_p(np.nan, "too few seeds") == "too few seeds"
    assert p_phrase("paired p", 0.012345) == "paired p = 0.012"
    assert p_phrase("paired p", np.nan, "no variance") == "paired p: no variance"


def test_fmt_ci_prints_no_interval_without_width():
    assert fmt_ci(0.8, 0.7, 0.9, 2) == "0.80 [0.70, 0.90]"
    assert fmt_ci(0.8, 0.8, 0.8, 2) == "0.80"  # make demo's "0.80 [0.80, 0.80]"
    assert fmt_ci(0.8, np.nan, np.nan, 2) == "0.80"


def test_a_claim_without_a_test_is_not_tested_never_supported():
    claim = Claim("x rises", True, "p = 0, 2 seeds", untested="too few seeds")
    assert not claim.supported and claim.verdict == "not tested (too few seeds)"
    assert Claim("x rises", True, "").verdict == "supported"
    assert Claim("x rises", False, "").verdict == "**not supported**"
    assert "| not tested (too few seeds) |" in claims_table([claim])


def test_combine_is_and_with_not_tested_between_supported_and_not():
    assert combine([(True, ""), (True, "")]) == (True, "")
    assert combine([(True, ""), (False, "too few seeds")]) == (False, "too few seeds")
    # a check that was tested and failed decides, whatever the others could not say
    assert combine([(False, ""), (True, "no variance")]) == (False, "")
    assert combine([(True, "no variance"), (True, "too few seeds")]) == (False, "no variance")


def test_machine_line_reads_the_recorded_cores_and_load(tmp_path):
    record = {
        "invocations": [
            {"cpus": 2, "load_max": 1.5, "seconds": 60.0},
            {"cpus": 2, "load_max": 3.2, "seconds": 60.0},
        ]
    }
    (tmp_path / "reproduce.json").write_text(json.dumps(record))
    line = machine_line(tmp_path, 120.0)
    assert "2.0 min" in line and "2 CPU cores" in line
    assert "3.2" in line and "beside other work" in line
    record["invocations"] = [{"cpus": 16, "load_max": 3.2, "seconds": 1.0}]
    (tmp_path / "reproduce.json").write_text(json.dumps(record))
    assert "16 CPU cores" in machine_line(tmp_path, 1.0) and "alone" in machine_line(tmp_path, 1.0)
    assert "no machine recorded" in machine_line(tmp_path / "missing", 1.0)


def _fake_experiment(missing: list[str]) -> Experiment:
    """An experiment whose report is one line and whose run set lacks ``missing``."""

    def write_report(out, preset, seconds, command):
        path = out / "report.md"
        path.write_text(f"# Report\n\n{seconds:.0f} s, {command}\n", encoding="utf-8")
        return path

    return Experiment(
        presets={"smoke": object()},
        run=lambda *a, **k: 0,
        missing=lambda out, preset: list(missing),
        write_report=write_report,
    )


def _folder(tmp_path):
    record = {"experiment": "agw", "preset": "smoke", "command": "sadrl x", "invocations": []}
    (tmp_path / "reproduce.json").write_text(json.dumps(record))
    return tmp_path


def test_a_report_over_an_incomplete_run_set_says_so_at_its_top(tmp_path, monkeypatch):
    from sadrl import reproduce

    monkeypatch.setattr(reproduce, "experiment", lambda name: _fake_experiment(["r1", "r2"]))
    out = _folder(tmp_path)
    with pytest.raises(SadrlError, match="incomplete: 2 run"):
        reproduce.report_folder(out)
    assert not (out / "report.md").exists()
    report, missing = reproduce.report_folder(out, allow_incomplete=True)
    assert missing == ["r1", "r2"]
    first, blank, title = report.read_text(encoding="utf-8").splitlines()[:3]
    assert first.startswith("> **Incomplete run set**: 2 run(s)") and "r1, r2" in first
    assert "--allow-incomplete" in first and blank == "" and title == "# Report"


def test_a_complete_report_has_no_incomplete_note(tmp_path, monkeypatch):
    from sadrl import reproduce

    monkeypatch.setattr(reproduce, "experiment", lambda name: _fake_experiment([]))
    report, missing = reproduce.report_folder(_folder(tmp_path), allow_incomplete=True)
    assert missing == [] and report.read_text(encoding="utf-8").startswith("# Report")


def test_tests_line_counts_finite_tests_raw_and_after_holm():
    import pandas as pd

    from sadrl.report import tests_line

    raw = pd.Series([0.01, 0.04, 0.2, np.nan])
    adjusted = pd.Series([0.03, 0.08, 0.2, np.nan])
    line = tests_line(raw, adjusted, "each domain", stated="the goal test")
    assert line.startswith("3 tests, 2 at p < 0.05 raw and 1 after Holm within each domain.")
    assert line.endswith("Pre-stated: the goal test.")
    assert "Exploratory" in tests_line(raw, adjusted, "the table")
