"""Provenance: what a run folder records of the code, libraries, machine and command."""

from __future__ import annotations

import json
import re
import subprocess

from sadrl.runtime.provenance import LIBRARIES, git_state, provenance, utc_now
from sadrl.training import TrainConfig, train
from sadrl.training.run import PROVENANCE_FILE


def test_git_state_of_this_checkout_and_of_a_folder_outside_any(tmp_path):
    state = git_state()
    head = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True)
    if head.returncode == 0:  # the tests run from a checkout (CI: a fresh clone)
        assert state is not None and state["commit"] == head.stdout.strip()
        assert isinstance(state["dirty"], bool)
    assert git_state(tmp_path) is None  # not a checkout: no commit, no error


def test_provenance_record_has_every_field():
    start = utc_now()
    record = provenance(start, utc_now(), ["sadrl", "train", "--lam", "0.5"])
    assert record["command"] == "sadrl train --lam 0.5"
    assert set(record["libraries"]) == set(LIBRARIES)
    assert record["libraries"]["numpy"] and record["libraries"]["torch"]
    assert re.fullmatch(r"\d+\.\d+\.\d+", record["python"])
    assert record["start"] <= record["end"] and record["host"]


def test_every_run_folder_says_how_it_was_made(tmp_path):
    config = TrainConfig.from_flat(
        env="CartPole-v1",
        algo="ppo",
        reward="additive",
        timesteps=256,
        algo_kwargs={"n_steps": 64, "batch_size": 32},
    )
    out = train(config, tmp_path / "run")
    record = json.loads((out / PROVENANCE_FILE).read_text())
    assert record["sadrl_version"] and record["start"] <= record["end"]
    assert record["git_commit"] is None or re.fullmatch(r"[0-9a-f]{40}", record["git_commit"])


def test_every_reproduce_invocation_records_the_code_that_ran_it(tmp_path):
    from sadrl.reproduce import _Clock
    from sadrl.runtime.provenance import code_identity
    from sadrl.runtime.storage import read_json

    meta = {"experiment": "agw", "preset": "smoke", "invocations": []}
    for _ in range(2):
        with _Clock(tmp_path / "reproduce.json", meta, every=60.0):
            pass
    invocations = read_json(tmp_path / "reproduce.json")["invocations"]
    mine = code_identity()
    assert set(mine) == {"sadrl_version", "git_commit", "git_dirty"}
    assert len(invocations) == 2
    assert all({k: i[k] for k in mine} == mine for i in invocations)
