"""sadrl bench runs and ends with one JSON line holding the documented keys (not values)."""

from __future__ import annotations

import json

from conftest import run_sadrl


def test_bench_prints_a_json_line_with_the_keys():
    result = run_sadrl("bench", "--quick", "--scale", "0.05", timeout=300)
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout.strip().splitlines()[-1])
    keys = ("ppo_speedup", "dqn_speedup", "surrogate_overhead", "env_steps_per_s")
    keys += ("env_reference_steps_per_s", "env_speedup", "preset_seconds")
    keys += ("preset_measured_alone", "single_env_steps_per_s", "single_env_reference_steps_per_s")
    keys += ("single_env_speedup",)
    for key in keys:
        assert key in data
    assert set(data["env_steps_per_s"]) == set(data["env_reference_steps_per_s"]) == {"sam", "agw"}
    assert set(data["env_speedup"]) == set(data["single_env_speedup"]) == {"sam", "agw"}
    single = data["single_env_steps_per_s"]
    assert set(single) == set(data["single_env_reference_steps_per_s"]) == {"sam", "agw"}
    assert all(v > 0 for v in single.values())
    assert 0.0 <= data["surrogate_overhead"] < 1.0


def test_measured_alone_reads_the_recorded_load():
    from sadrl.bench import measured_alone

    def meta(*loads):
        return {"invocations": [{"seconds": 1.0, "cpus": 2, "load_max": x} for x in loads]}

    assert measured_alone(meta(1.9, 2.3)) is True
    assert measured_alone(meta(1.9, 4.2)) is False
    assert measured_alone({"invocations": [{"seconds": 1.0}]}) is None  # older records


def test_a_reproduction_records_its_load_and_cores(tmp_path):
    from sadrl.reproduce import _Clock
    from sadrl.runtime.storage import read_json

    meta = {"invocations": []}
    with _Clock(tmp_path / "reproduce.json", meta):
        pass
    (entry,) = read_json(tmp_path / "reproduce.json")["invocations"]
    assert entry["cpus"] >= 1 and entry["load_max"] >= 0.0


def test_env_ratios_pair_the_measurements_of_each_round(monkeypatch):
    """Each figure is a median over rounds; a ratio is the median of the rounds' own
    batched/reference (or single/reference) ratios, not a ratio of medians."""
    import itertools

    from sadrl import bench

    # per round, in measuring order: sam single, sam batched, agw single, agw batched,
    # sam reference, agw reference
    rounds = [
        [1.0, 100.0, 1.0, 300.0, 10.0, 10.0],
        [1.0, 400.0, 1.0, 300.0, 10.0, 30.0],
        [1.0, 90.0, 1.0, 300.0, 1.0, 15.0],
    ]
    values = itertools.chain.from_iterable(rounds)
    monkeypatch.setattr(bench, "_timed", lambda fn: next(values))
    out = bench.env_throughput(3_000, rounds=3)
    assert out["sam_batched"] == 100.0 and out["sam_reference"] == 10.0
    assert out["sam_ratio"] == 40.0  # rounds: 10, 40, 90 (a ratio of medians: 10)
    assert out["agw_ratio"] == 20.0  # rounds: 30, 10, 20
    assert out["sam_single"] == 1.0
    assert out["sam_single_ratio"] == 0.1  # rounds: 0.1, 0.1, 1
    assert out["agw_single_ratio"] == 1.0 / 15.0  # rounds: 1/10, 1/30, 1/15
    monkeypatch.setattr(bench, "_references", lambda: None)
    values = itertools.chain.from_iterable(rounds)
    out = bench.env_throughput(3_000, rounds=3)
    assert out["sam_reference"] is None and out["agw_ratio"] is None
    assert out["agw_single_ratio"] is None
