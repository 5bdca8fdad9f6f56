"""The opponents study's cache: what an evaluated agent leaves, and what is missing."""

from __future__ import annotations

from sadrl.experiments.opponents import PRESETS, is_done, missing
from sadrl.experiments.opponents.compute import stems


def test_an_agent_is_done_when_every_file_it_writes_is_there(tmp_path):
    stem = str(tmp_path / "agent")
    for suffix in (".parquet", ".csv"):
        (tmp_path / f"agent{suffix}").write_text("")
    assert is_done("sam", stem)  # no goal recogniser in Sharks and Minnows
    assert not is_done("agw", stem)  # the grid world's agents have a goal curve too
    (tmp_path / "agent.goal.csv").write_text("")
    assert is_done("agw", stem)


def test_missing_names_every_agent_and_the_calibration(tmp_path):
    names = missing(tmp_path, PRESETS["smoke"])
    assert names[-1] == "calibration.json"
    assert len(names) == len(stems(tmp_path, PRESETS["smoke"])) + 1
    assert all(n.startswith(("agents/static/", "agents/learning/")) for n in names[:-1])
