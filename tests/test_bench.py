"""sadrl bench runs and ends with one JSON line holding the documented keys (not values)."""

from __future__ import annotations

import json

from conftest import run_sadrl


def test_bench_prints_a_json_line_with_the_keys():
    result = run_sadrl("bench", "--quick", "--scale", "0.05", timeout=300)
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout.strip().splitlines()[-1])
    for key in ("ppo_speedup", "dqn_speedup", "surrogate_overhead", "env_steps_per_s"):
        assert key in data
    assert set(data["env_steps_per_s"]) == {"sam", "agw"}
    assert 0.0 <= data["surrogate_overhead"] < 1.0
