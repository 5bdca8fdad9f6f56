"""Shared fixtures: a scripted test env with injected policy-free dynamics, one torch thread."""

from __future__ import annotations

import contextlib
import io
import subprocess
import sys
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

from sadrl.runtime.executors import init_process

init_process()  # as every entry point does: one torch and OpenMP thread, Agg figures


class ScriptedEnv(gym.Env):
    """Observations drawn from ``np_random`` over ``obs_values``; ends after ``length`` steps.

    The episode terminates at ``length`` with ``info["task_outcome"] = outcome`` (unless
    ``give_outcome`` is False); the reward is 0 per step and ``final_reward`` at the end.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(
        self,
        length: int = 50,
        continuous: bool = False,
        action_dim: int = 2,
        outcome: float = 1.0,
        final_reward: float = 1.0,
        give_outcome: bool = True,
        obs_values: tuple[float, ...] = (-0.5, 0.5),
        obs_dim: int = 3,
    ) -> None:
        self.length = length
        self.outcome = outcome
        self.final_reward = final_reward
        self.give_outcome = give_outcome
        self.obs_values = np.asarray(obs_values, dtype=np.float32)
        self.observation_space = spaces.Box(-1.0, 1.0, (obs_dim,), dtype=np.float32)
        self.action_space = (
            spaces.Box(-1.0, 1.0, (action_dim,), dtype=np.float32)
            if continuous
            else spaces.Discrete(4)
        )
        self.t = 0

    def _obs(self) -> np.ndarray:
        return self.np_random.choice(self.obs_values, size=self.observation_space.shape).astype(
            np.float32
        )

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.t = 0
        return self._obs(), {}

    def step(self, action):
        self.t += 1
        done = self.t >= self.length
        info: dict[str, Any] = {}
        if done and self.give_outcome:
            info["task_outcome"] = self.outcome
        return self._obs(), self.final_reward if done else 0.0, done, False, info


@pytest.fixture
def scripted_env():
    """Factory for :class:`ScriptedEnv` instances."""
    return ScriptedEnv


def run_episode(env: gym.Env, policy, seed: int | None = None):
    """Roll one episode with ``policy(obs) -> action``; returns (rewards, final info)."""
    obs, _ = env.reset(seed=seed)
    rewards = []
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        rewards.append(reward)
        if terminated or truncated:
            return rewards, info


def run_sadrl(*args: str, timeout: float = 900) -> subprocess.CompletedProcess[str]:
    """Run the ``sadrl`` command in a fresh interpreter and capture its output."""
    cmd = [sys.executable, "-m", "sadrl.cli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def run_main(*args: str) -> subprocess.CompletedProcess[str]:
    """Run ``sadrl.cli.main`` in this process, as :func:`run_sadrl` runs the command, and
    capture its exit code and output: the same answer without a new interpreter's 4-7 s
    of imports (argparse's own errors exit through ``SystemExit``, caught here)."""
    from sadrl.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(args))
        except SystemExit as stop:
            code = stop.code if isinstance(stop.code, int) else 1
    return subprocess.CompletedProcess(list(args), code, out.getvalue(), err.getvalue())


def _reproduce_smoke(root, name: str):
    out = root / name
    result = run_sadrl(
        "reproduce", name, "--preset", "smoke", "--out", str(out), "--no-progress", timeout=900
    )
    assert result.returncode == 0, result.stderr
    return out


@pytest.fixture(scope="session")
def agw_smoke(tmp_path_factory):
    """The folder of ``sadrl reproduce agw --preset smoke``, run once per session."""
    return _reproduce_smoke(tmp_path_factory.mktemp("smoke"), "agw")


@pytest.fixture(scope="session")
def sam_smoke(tmp_path_factory):
    """The folder of ``sadrl reproduce sam --preset smoke``, run once per session."""
    return _reproduce_smoke(tmp_path_factory.mktemp("smoke"), "sam")


@pytest.fixture(scope="session")
def variants_smoke(tmp_path_factory):
    """The folder of ``sadrl reproduce agw-variants --preset smoke``, run once per session."""
    return _reproduce_smoke(tmp_path_factory.mktemp("smoke"), "collapse")


@pytest.fixture(scope="session")
def methods_smoke(tmp_path_factory):
    """The folder of ``sadrl reproduce methods --preset smoke``, run once per session."""
    return _reproduce_smoke(tmp_path_factory.mktemp("smoke"), "methods")


@pytest.fixture(scope="session")
def all_smoke(tmp_path_factory):
    """The folder of ``sadrl reproduce all --preset smoke``, run once per session."""
    return _reproduce_smoke(tmp_path_factory.mktemp("smoke"), "all")


def without_models(src, dst, report_files):
    """A copy of the reproduction ``src`` that no policy can be loaded from, its report
    removed: every saved model and checkpoint is deleted, and each run keeps an empty
    model.zip (a run folder without one is not a finished run, sadrl.runtime.layout)."""
    import shutil

    shutil.copytree(src, dst)
    for path in dst.rglob("*.zip"):
        path.unlink()
    for config in (dst / "runs").glob("*/config.json"):
        (config.parent / "model.zip").write_bytes(b"")
    for name in report_files:
        (dst / name).unlink()
    shutil.rmtree(dst / "figures")
    return dst


def stable_lines(report) -> list[str]:
    """A report's lines but its wall time (reproduce.json's total, which grows by the
    time each reproduce invocation spends writing its report)."""
    return [x for x in report.read_text().splitlines() if not x.startswith("- Wall time:")]


#: Tests of the second tier (``make test-all``; ``.ci/run`` runs both tiers): those that
#: need a smoke reproduction, the cluster executors, and kills of real sweeps.
SMOKE_FIXTURES = frozenset(
    {"agw_smoke", "sam_smoke", "variants_smoke", "methods_smoke", "all_smoke"}
)
SECOND_TIER_FILES = frozenset({"test_cluster_executors.py"})
SECOND_TIER_TESTS = frozenset(
    {
        "test_a_killed_sweep_resumes_to_the_same_finished_runs",
        "test_two_sweeps_on_one_out_train_every_run_once",
        "test_a_resumed_reproduction_with_another_preset_is_refused_even_after_an_early_kill",
        "test_workers_exit_when_their_parent_is_killed",
        "test_a_deterministic_sam_play_is_the_same_batched_or_one_episode_at_a_time",
        # three of the slowest of the fast tier (10-18 s each alone; make test was 326 s)
        "test_no_updates_no_drift",
        "test_evaluate_adversaries_writes_the_table_and_rejects_unknown_names",
        "test_bench_prints_a_json_line_with_the_keys",
    }
)


def pytest_collection_modifyitems(config, items):
    """Mark the second tier ``slow``: ``make test`` leaves it out, ``make test-all`` runs
    everything."""
    for item in items:
        name = getattr(item, "originalname", item.name)
        if (
            SMOKE_FIXTURES & set(getattr(item, "fixturenames", ()))
            or item.path.name in SECOND_TIER_FILES
            or name in SECOND_TIER_TESTS
        ):
            item.add_marker(pytest.mark.slow)
