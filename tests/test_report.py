"""The reports' building blocks: p values and the machine line read from reproduce.json."""

from __future__ import annotations

import json

import numpy as np

from sadrl.report import fmt_p, machine_line


def test_fmt_p_two_digits_and_a_dash_for_none():
    assert fmt_p(0.012345) == "0.012"
    assert fmt_p(np.nan) == "—"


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
