"""The opponents study's report sections, each on a table made by hand."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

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
            | {"n_seeds": 2, "untested": "too few seeds"}
            for training in ("static", "learning")
        ]
    )
    table = "\n".join(_comparison_lines({"comparisons": comp}))
    assert "| too few seeds | n/a | 2 |" in table and "untested" not in table
