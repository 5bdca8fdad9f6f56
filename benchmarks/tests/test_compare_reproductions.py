"""benchmarks.compare_reproductions: equal tables agree, a changed number is found."""

from __future__ import annotations

import pandas as pd

from benchmarks.compare_reproductions import compare_folders, compare_tables, main


def _summary(**changes):
    frame = pd.DataFrame(
        {
            "lam": [0.0, 0.5],
            "win": [0.90, 0.80],
            "win_lo": [0.85, 0.70],
            "win_hi": [0.95, 0.88],
            "family": ["tree-3", "sequence"],
        }
    )
    for col, values in changes.items():
        frame[col] = values
    return frame


def test_equal_tables_agree_and_a_changed_number_is_found():
    assert compare_tables("s", _summary(), _summary()) == []
    (diff,) = compare_tables("s", _summary(), _summary(win=[0.90, 0.81]))
    assert diff.column == "win" and diff.rows == 1
    assert compare_tables("s", _summary(), _summary(win=[0.90, 0.81]), tolerance=0.02) == []
    (text,) = compare_tables("s", _summary(), _summary(family=["tree-3", "knn"]))
    assert text.column == "family"
    # how long a fit took is not a result
    slow = _summary(seconds=[1.0, 2.0]), _summary(seconds=[3.0, 9.0])
    assert compare_tables("s", *slow) == []


def test_bounds_named_inside_the_column_name_are_found():
    ref = pd.DataFrame(
        {
            "lam": [0.0, 0.8],
            "success_eval": [0.9, 0.1],
            "success_lo_eval": [0.8, 0.0],
            "success_hi_eval": [0.95, 0.2],
        }
    )
    fast = ref.assign(success_eval=[0.85, 0.6], success_lo_eval=[0.7, 0.3])
    (diff,) = compare_tables("summary", ref, fast, within_intervals=True)
    assert (diff.column, diff.rows) == ("success_eval", 1)  # λ = 0.8: 0.6 is outside


def test_within_intervals_accepts_a_value_inside_the_reference_interval():
    other = _summary(win=[0.86, 0.72], win_lo=[0.0, 0.0], win_hi=[1.0, 1.0])
    assert compare_tables("s", _summary(), other, within_intervals=True) == []
    outside = _summary(win=[0.96, 0.72])
    (diff,) = compare_tables("s", _summary(), outside, within_intervals=True)
    assert diff.column == "win" and diff.rows == 1


def test_folders_and_exit_codes(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for folder, table in ((a, _summary()), (b, _summary(win=[0.5, 0.8]))):
        (folder / "runs" / "x").mkdir(parents=True)
        table.to_csv(folder / "summary.csv", index=False)
        table.to_csv(folder / "runs" / "x" / "ignored.csv", index=False)
    shared, diffs, only = compare_folders(a, b)
    assert shared == ["summary.csv"] and len(diffs) == 1 and only == []
    assert main([str(a), str(b)]) == 1
    assert main([str(a), str(a)]) == 0
    assert main([str(a), str(tmp_path / "missing")]) == 2
