"""The opponents study's report sections, each on a table made by hand."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

from sadrl.experiments.opponents import LEARNING_RULE, SAM_LEARNING
from sadrl.experiments.opponents.exploit_report import measure_cell
from sadrl.experiments.opponents.report import _calibration_lines, _comparison_lines


def test_measure_cell_formats_one_row_and_is_empty_without_one():
    succ = pd.DataFrame(
        [
            {
                "domain": "agw",
                "training": "static",
                "lam": 0.5,
                "measure": "static",
                "value": 0.5,
                "ci_low": 0.25,
                "ci_high": 0.75,
            }
        ]
    )
    assert measure_cell(succ, "agw", "static", 0.5, "static") == "0.500 [0.250, 0.750]"
    assert measure_cell(succ, "agw", "static", 0.5, "learning") == ""


def test_calibration_section_says_what_was_chosen_and_whether_the_rule_was_met(tmp_path):
    assert _calibration_lines(tmp_path) == []  # not calibrated yet
    rows = [
        {"domain": "agw", "seed": 0, "level": [0.15, 1], "static": 0.9, "learning": 0.8}
        | {"exploitability": 0.1},
        {"domain": "sam", "seed": 0, "level": [0.7], "lead": 0.4},
    ]
    cal = {
        "rows": rows,
        "agw": {"level": [0.15, 1], "rule": "weakest", "met": False},
        "sam": {"level": [0.7], "rule": "nearest 0.5", "met": True},
    }
    (tmp_path / "calibration.json").write_text(json.dumps(cal))
    text = "\n".join(_calibration_lines(tmp_path))
    assert "| 0.15, 1 | 0.9 | 0.8 | 0.1 |" in text
    assert "Chosen: (0.15, 1), by the rule: weakest (NOT met" in text
    assert "Chosen: speed 0.7, by the rule: nearest 0.5 (met)." in text


def test_comparison_table_says_why_a_p_is_missing():
    comp = pd.DataFrame(
        [
            {"domain": "agw", "training": training, "lam": 0.8, "measure": "exploitability"}
            | {"difference": -0.1, "lo": -0.3, "hi": 0.1, "p": np.nan, "p_welch": np.nan}
            | {"n_seeds": 2, "untested": "too few seeds", "p_holm": np.nan}
            for training in ("static", "learning")
        ]
    )
    table = "\n".join(_comparison_lines({"comparisons": comp}))
    assert "| too few seeds | n/a | 2 |" in table and "untested" not in table
    assert "0 tests, 0 at p < 0.05 raw and 0 after Holm" in table  # untested: no test


def test_calibration_section_shows_the_learning_shark_or_says_it_is_not_calibrated(tmp_path):
    rows = [
        {"domain": "sam", "seed": 0, "level": [0.7], "lead": 0.4},
        {"domain": "sam", "part": "sam_learning", "seed": 0, "level": [0.7], "learning": 0.3},
        {"domain": "sam", "part": "sam_learning", "seed": 0, "level": [1.0], "learning": 0.02},
    ]
    cal = {"rows": rows, "sam": {"level": [0.7], "rule": "nearest 0.5", "met": True}}
    (tmp_path / "calibration.json").write_text(json.dumps(cal))
    text = "\n".join(_calibration_lines(tmp_path))
    assert "The learning shark's speed is not calibrated" in text and LEARNING_RULE in text
    assert "| 0.7 | 0.4 |" in text  # the lead shark's table, without the learning rows
    cal[SAM_LEARNING] = {"level": [0.7], "rule": LEARNING_RULE, "met": True}
    (tmp_path / "calibration.json").write_text(json.dumps(cal))
    text = "\n".join(_calibration_lines(tmp_path))
    assert "| 0.7 | 0.3 |" in text and "| 1 | 0.02 |" in text
    assert (
        f"Chosen: speed 0.7, by the rule (stated before the runs): {LEARNING_RULE} (met)." in text
    )
    assert "sits at its ceiling" in text


def test_sam_exploit_table_shows_both_exploitabilities_and_says_which_is_at_its_ceiling():
    from sadrl.experiments.opponents.exploit_report import _sam_exploit

    measures = ("static", "learning", "exploitability", "static@learn", "learning@learn")
    succ = pd.DataFrame(
        [
            {"domain": "sam", "training": "static", "lam": 0.0, "measure": m}
            | {"value": 0.5, "ci_low": 0.4, "ci_high": 0.6}
            for m in (*measures, "exploitability@calibrated")
        ]
    )
    text = "\n".join(_sam_exploit({"success": succ, "outcomes": pd.DataFrame()}))
    header = next(line for line in text.splitlines() if line.startswith("| trained against"))
    assert "| exploitability |" in header and "| exploitability@calibrated |" in header
    assert "sits at its ceiling" in text and "SaM's claim uses" in text
