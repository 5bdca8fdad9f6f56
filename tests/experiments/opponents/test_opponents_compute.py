"""The opponents study's cache: what an evaluated agent leaves, what is missing, and an
agent cached by older code topped up with the plays it lacks."""

from __future__ import annotations

import dataclasses

import pandas as pd

from sadrl.experiments.opponents import (
    PRESETS,
    AgentTask,
    compute,
    is_done,
    missing,
    opponent_names,
    task_done,
)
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


def _cached_agent(tmp_path, opponents, domain="sam"):
    """An agent cached by ``agent_task``'s files, its episodes against ``opponents``."""
    stem = str(tmp_path / "agent")
    rows = [{"opponent": o, "policy": "sampled", "success": True} for o in opponents]
    pd.DataFrame(rows).assign(domain=domain, training="static").to_parquet(stem + ".parquet")
    (tmp_path / "agent.csv").write_text("")
    return stem


def _task(stem, learn=(0.7,)):
    return AgentTask("run", stem, "sam", "static", 5, 2, (0.8,), (10,), learn)


def test_a_sam_agent_also_plays_both_sharks_at_the_learning_sharks_speed():
    names = opponent_names(_task("x"))
    assert names[-2:] == ["static@learn", "learning@learn"]
    assert "static@learn" not in opponent_names(_task("x", learn=()))


def test_an_agent_cached_before_the_calibrated_plays_is_not_done(tmp_path):
    stem = _cached_agent(tmp_path, ["static", "learning", "lead", "lead@h10", "rollout@h10"])
    assert is_done("sam", stem)  # its files are there ...
    assert not task_done(_task(stem))  # ... but not the learning shark at its speed
    stem = _cached_agent(tmp_path, opponent_names(_task(stem)))
    assert task_done(_task(stem))


def test_a_cached_agent_gets_only_the_plays_it_lacks(tmp_path, monkeypatch):
    old = ["static", "learning", "lead", "lead@h10", "rollout@h10"]
    stem = _cached_agent(tmp_path, old)
    played = []

    def fake_evaluate(model, cfg, episodes, **kwargs):
        played.append((cfg, kwargs["warmup"], kwargs["deterministic"]))
        return pd.DataFrame({"success": [False] * episodes})

    monkeypatch.setattr(compute, "evaluate_model", fake_evaluate)
    plays = [(o, "sampled", o, 0, False) for o in old]
    plays += [
        ("static@learn", "sampled", "s", 0, False),
        ("learning@learn", "sampled", "l", 2, False),
    ]
    assert compute._top_up(_task(stem), None, plays)
    assert played == [("s", 0, False), ("l", 2, False)]  # the learning one after its warm-up
    frame = pd.read_parquet(stem + ".parquet")
    assert frame["opponent"].tolist() == old + ["static@learn"] * 5 + ["learning@learn"] * 5
    assert set(frame["training"]) == {"static"} and set(frame["domain"]) == {"sam"}
    # a missing judged (static) play means the agent is evaluated from scratch
    stem = _cached_agent(tmp_path, ["learning"])
    assert not compute._top_up(_task(stem), None, [("static", "sampled", "x", 0, False)])


def test_opponent_names_are_the_opponents_played(tmp_path):
    from sadrl.experiments import agw, sam

    for domain, exp in (("agw", agw), ("sam", sam)):
        config = exp.configs(exp.PRESETS["smoke"], tmp_path)[0]
        task = AgentTask(
            "run", "x", domain, "static", 5, 2, (1.0, 1) if domain == "agw" else (0.8,), (10,)
        )
        if domain == "sam":
            task = dataclasses.replace(task, learn=(0.7,))
        plays = compute._plays(task, config)
        assert list(dict.fromkeys(p[0] for p in plays)) == opponent_names(task)
        if domain == "sam":  # the learning shark at its speed, after the warm-up
            learn = {p[0]: p for p in plays}["learning@learn"]
            assert learn[2].env_kwargs["shark_speed_fraction"] == 0.7 and learn[3] == 2
            assert learn[4] is False  # sampled, as SaM's other plays
