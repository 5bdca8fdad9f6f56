"""benchmarks.compare_paths: per-seed means and paired differences by hand."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from benchmarks.compare_paths import compare, main, markdown
from sadrl.analysis.stats import paired_difference


def _per_run(success, deception, lam=0.8):
    seeds = range(len(success))
    return pd.DataFrame(
        {
            "lam": lam,
            "seed": list(seeds),
            "success_final": success,
            "deception_final": deception,
            "n_final": 300,
            "success_eval": success,
            "deception_eval": deception,
            "n_eval": 300,
        }
    )


def test_the_difference_is_paired_by_seed():
    ref = _per_run([0.1, 0.2, 0.3], [0.30, 0.25, 0.20])
    other = _per_run([0.2, 0.3, 0.4], [0.40, 0.35, 0.30])  # each seed +0.1, +0.1
    table = compare({"paper": ref, "fast": other}).set_index(["path", "measure"])
    row = table.loc[("fast", "success_final")]
    assert row["diff"] == pytest.approx(0.1) and row["n_pairs"] == 3
    assert row["diff_lo"] == pytest.approx(0.1) and row["diff_hi"] == pytest.approx(0.1)
    assert row["mean"] == pytest.approx(0.3)
    assert 0.0 <= row["lo"] <= row["mean"] <= row["hi"] <= 1.0
    # the reference path has no difference from itself
    assert np.isnan(table.loc[("paper", "success_final"), "diff"])
    # seeds are matched by number, not by row order
    shuffled = other.iloc[::-1].reset_index(drop=True)
    again = compare({"paper": ref, "fast": shuffled}).set_index(["path", "measure"])
    assert again.loc[("fast", "deception_final"), "diff"] == pytest.approx(0.1)


def test_rates_stay_in_the_unit_interval_and_other_measures_get_t_intervals():
    ref = _per_run([0.0, 0.01, 0.0], [0.2, 0.5, 0.9])
    row = compare({"paper": ref}).set_index("measure")
    assert 0.0 <= row.loc["success_final", "lo"] < row.loc["success_final", "hi"] <= 1.0
    d = paired_difference(pd.Series([0.2, 0.5, 0.9]), pd.Series([0.0, 0.0, 0.0]))
    assert row.loc["deception_final", "lo"] == pytest.approx(d["lo"])


def test_markdown_has_a_row_per_lambda_and_a_column_per_path():
    table = compare(
        {
            "paper": pd.concat([_per_run([0.1, 0.2], [0.3, 0.3], lam) for lam in (0.0, 0.8)]),
            "fast": _per_run([0.5, 0.6], [0.4, 0.5]),
        }
    )
    text = markdown(table, "success_final", "goal")
    assert "| `paper` | `fast` |" in text
    assert text.count("\n| 0 |") == 1 and text.count("\n| 0.8 |") == 1
    assert "+0.40" in text


def test_a_difference_over_fewer_seeds_says_so():
    ref = _per_run([0.1, 0.2], [0.3, 0.3])  # seeds 0, 1
    other = _per_run([0.5, 0.6, 0.7], [0.4, 0.5, 0.6])  # seeds 0, 1, 2
    text = markdown(compare({"paper": ref, "fast": other}), "success_final", "goal")
    assert "(2 paired seeds)" in text


def test_two_runs_of_one_seed_are_refused(tmp_path, monkeypatch):
    import benchmarks.compare_paths as cp

    frame = pd.DataFrame(
        {
            "run_id": ["a", "b"],
            "lam": [0.8, 0.8],
            "seed": [0, 0],
            "episode": [0, 0],
            "success": [True, False],
            "deception": [0.3, 0.4],
        }
    )
    monkeypatch.setattr(cp, "load_episodes", lambda root, phase: frame)
    with pytest.raises(ValueError, match="more than one"):
        cp.per_run(tmp_path)


def test_bad_input_exits_2(tmp_path, capsys):
    assert main(["no-equals-sign"]) == 2
    assert main([f"a={tmp_path}"]) == 2
    assert "compare_paths:" in capsys.readouterr().err
