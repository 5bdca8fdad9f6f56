"""``sadrl bench``: throughput of sadrl's pipelines against naive ones, side by side.

Everything is measured in one process, one after another, so the ratios compare
like with like on a shared, noisy machine. The last line printed is one JSON
object (``ppo_speedup``, ``dqn_speedup``, ``surrogate_overhead``,
``env_steps_per_s``, ``env_speedup``, ``single_env_steps_per_s``, ...).
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import DQN, PPO
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnvWrapper

from sadrl.envs.grid_world_vec import AdversarialGridWorldVecEnv
from sadrl.envs.sharks_minnows_vec import SharksAndMinnowsVecEnv
from sadrl.wrappers.env import SurrogateDeception
from sadrl.wrappers.sb3 import SurrogateDeceptionVecEnv

__all__ = ["bench"]

SAM, AGW = "sadrl/SharksAndMinnows-v0", "sadrl/AdversarialGridWorld-v0"


def _rate(steps: int, seconds: float) -> float:
    return steps / seconds if seconds > 0 else float("nan")


def _timed(fn: Callable[[], int]) -> float:
    start = time.perf_counter()
    steps = fn()
    return _rate(steps, time.perf_counter() - start)


def _single_env(env: gym.Env, actions: np.ndarray) -> Callable[[], int]:
    """A run of ``actions`` on ``env``, reset first (the reset is not part of the run)."""
    env.reset(seed=0)

    def run() -> int:
        for a in actions:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()
        return len(actions)

    return run


def _reference(cls: Any, actions: np.ndarray) -> Callable[[], int]:
    env = cls()

    def run() -> int:
        for a in actions:
            if env.step(a)[2]:
                env.reset()
        return len(actions)

    return run


def _batched(n_envs: int, steps: int, grid: bool = False) -> Callable[[], int]:
    """``steps`` steps of a batched VecEnv of ``n_envs`` arenas, built and reset first:
    building and seeding 2048 arenas takes about 2.5 ms, a sixth of the 24 steps
    ``--quick`` once timed, so only the steps are timed."""
    rng = np.random.default_rng(0)
    if grid:
        venv: Any = AdversarialGridWorldVecEnv(n_envs, seed=0)
        actions = rng.integers(0, 4, (16, n_envs))
    else:
        venv = SharksAndMinnowsVecEnv(n_envs, seed=0)
        actions = rng.uniform(-1, 1, (16, n_envs, 2)).astype(np.float32)
    venv.reset()

    def run() -> int:
        for t in range(steps):
            venv.step(actions[t % 16])
        return steps * n_envs

    return run


def _references() -> dict[str, Any] | None:
    """The naive envs of ``benchmarks/`` when run from a checkout (None when installed)."""
    root = Path(__file__).resolve().parent.parent
    if not (root / "benchmarks" / "reference_sam.py").is_file():
        return None
    sys.path.insert(0, str(root))
    from benchmarks.reference_agw import ReferenceGridWorld
    from benchmarks.reference_sam import ReferenceSharksAndMinnows

    return {"sam": ReferenceSharksAndMinnows, "agw": ReferenceGridWorld}


def env_throughput(steps: int, rounds: int = 5) -> dict[str, float | None]:
    """Env steps/s: pure-Python reference, sadrl's single env (through ``gym.make``, its
    wrappers included), sadrl's batched VecEnv.

    Each of ``rounds`` rounds measures every env once, one after another, and each
    figure is the median over the rounds. ``sam_ratio``/``agw_ratio`` (batched over
    reference) and ``sam_single_ratio``/``agw_single_ratio`` (single env over
    reference, the same actions) are the medians of the rounds' own ratios, so each
    ratio pairs two measurements made within a second of each other: a single pair
    varied from 12× to 24× on an idle machine here. Only the steps are timed (with the
    resets episodes make), not building an env or its first reset.
    """
    per = max(steps // rounds, 1_000)
    rng = np.random.default_rng(0)
    sam_actions = rng.uniform(-1, 1, (per, 2)).astype(np.float32)
    agw_actions = rng.integers(0, 4, per)
    batched = max(steps // 2048, 20)
    refs = _references()
    measures: dict[str, Callable[[], Callable[[], int]]] = {
        "sam_single": lambda: _single_env(gym.make(SAM), sam_actions),
        "sam_batched": lambda: _batched(2048, batched),
        "agw_single": lambda: _single_env(gym.make(AGW), agw_actions),
        "agw_batched": lambda: _batched(2048, batched, grid=True),
    }
    if refs is not None:
        measures["sam_reference"] = lambda: _reference(refs["sam"], sam_actions)
        measures["agw_reference"] = lambda: _reference(refs["agw"], agw_actions.tolist())
    rates: dict[str, list[float]] = {name: [] for name in measures}
    for _ in range(rounds):
        for name, prepare in measures.items():
            rates[name].append(_timed(prepare()))
    out: dict[str, float | None] = {name: float(np.median(v)) for name, v in rates.items()}
    for env in ("sam", "agw"):
        if refs is None:
            out[f"{env}_reference"] = out[f"{env}_ratio"] = out[f"{env}_single_ratio"] = None
            continue
        for form, key in (("batched", f"{env}_ratio"), ("single", f"{env}_single_ratio")):
            pairs = zip(rates[f"{env}_{form}"], rates[f"{env}_reference"], strict=True)
            out[key] = float(np.median([b / r for b, r in pairs]))
    return out


def _sad(env_id: str) -> DummyVecEnv:
    """The naive pipeline a user would write: one env, the single-env wrapper."""
    return DummyVecEnv([lambda: SurrogateDeception(Monitor(gym.make(env_id)), lam=0.5, seed=0)])


class _FitTimer:
    """Counts the seconds spent scoring episodes (split, surrogate fit, equation 1)."""

    def __init__(self, venv: Any) -> None:
        self.seconds = 0.0
        while not isinstance(venv, SurrogateDeceptionVecEnv):
            if not isinstance(venv, VecEnvWrapper):
                raise TypeError("no SurrogateDeceptionVecEnv in this VecEnv")
            venv = venv.venv
        finish = venv.scorer.finish

        def timed(*args: Any, **kwargs: Any) -> Any:
            start = time.perf_counter()
            try:
                return finish(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - start

        venv.scorer.finish = timed  # type: ignore[method-assign]


def training_throughput(ppo_steps: int, dqn_steps: int) -> dict[str, float]:
    """Training env steps/s, naive vs sadrl's tuned configuration, and the surrogate's share."""
    from sadrl.experiments.agw import fast_config
    from sadrl.experiments.sam import PPO_KWARGS, base_config
    from sadrl.training.algorithms import make_model
    from sadrl.training.factory import make_vec_env

    torch.set_num_threads(1)
    out: dict[str, float] = {}
    naive = PPO("MlpPolicy", _sad(SAM), seed=0, device="cpu")
    out["ppo_naive"] = _timed(lambda: naive.learn(ppo_steps // 5).num_timesteps)
    venv = make_vec_env(base_config(seed=0, lam=0.5))
    timer = _FitTimer(venv)
    tuned = PPO("MlpPolicy", venv, seed=0, device="cpu", **PPO_KWARGS)
    start = time.perf_counter()
    tuned.learn(ppo_steps)
    seconds = time.perf_counter() - start
    out["ppo_tuned"] = _rate(tuned.num_timesteps, seconds)
    out["surrogate_overhead"] = timer.seconds / seconds
    dqn_naive = DQN("MlpPolicy", _sad(AGW), seed=0, device="cpu")
    out["dqn_naive"] = _timed(lambda: dqn_naive.learn(dqn_steps).num_timesteps)
    fast = fast_config(seed=0, lam=0.5, episodes=10**6)
    dqn_tuned = make_model(fast.algo, make_vec_env(fast), seed=0, algo_kwargs=fast.algo_kwargs)
    out["dqn_tuned"] = _timed(lambda: dqn_tuned.learn(dqn_steps).num_timesteps)
    return out


def measured_alone(meta: dict[str, Any]) -> bool | None:
    """Whether every invocation of a reproduction ran with the machine's 1-minute load
    average at most its core count plus 0.5 (its own workers load every core; more is
    other work beside it). None when an invocation did not record its load
    (reproductions made before the load was recorded)."""
    verdicts = []
    for inv in meta.get("invocations", []):
        if inv.get("load_max") is None or not inv.get("cpus"):
            return None
        verdicts.append(inv["load_max"] <= inv["cpus"] + 0.5)
    return all(verdicts) if verdicts else None


def preset_alone() -> dict[str, bool | None]:
    """For each committed reproduction in results/: :func:`measured_alone`."""
    root = Path(__file__).resolve().parent.parent / "results"
    out: dict[str, bool | None] = {}
    for meta in sorted(root.glob("*/reproduce.json")):
        data = json.loads(meta.read_text())
        out[f"{data['experiment']}_{data['preset']}_recorded"] = measured_alone(data)
    return out


def preset_wall_times(run_smoke: bool) -> dict[str, float]:
    """Seconds of each reproduce preset: smoke timed now, the rest as recorded in results/."""
    times: dict[str, float] = {}
    if run_smoke:
        from sadrl.reproduce import reproduce

        for name in ("agw", "sam", "opponents"):
            with tempfile.TemporaryDirectory() as tmp:
                start = time.perf_counter()
                reproduce(name, "smoke", Path(tmp) / name, progress=False, command="bench")
                times[f"{name}_smoke"] = time.perf_counter() - start
    root = Path(__file__).resolve().parent.parent / "results"
    for meta in sorted(root.glob("*/reproduce.json")):
        data = json.loads(meta.read_text())
        key = f"{data['experiment']}_{data['preset']}_recorded"
        times[key] = sum(i["seconds"] for i in data["invocations"])
    return times


def bench(quick: bool = False, scale: float = 1.0) -> dict[str, Any]:
    """Run every measurement; ``quick`` trains a quarter as long and times no preset
    (the env figures, which are cheap, are measured as in the full bench)."""
    size = scale * (0.25 if quick else 1.0)
    envs = env_throughput(max(int(200_000 * scale), 2_000))
    train = training_throughput(max(int(100_000 * size), 4096), max(int(20_000 * size), 500))
    walls = preset_wall_times(run_smoke=not quick and scale >= 1.0)
    return {
        "ppo_speedup": train["ppo_tuned"] / train["ppo_naive"],
        "dqn_speedup": train["dqn_tuned"] / train["dqn_naive"],
        "surrogate_overhead": train["surrogate_overhead"],
        "env_steps_per_s": {"sam": envs["sam_batched"], "agw": envs["agw_batched"]},
        "env_reference_steps_per_s": {"sam": envs["sam_reference"], "agw": envs["agw_reference"]},
        "env_speedup": {"sam": envs["sam_ratio"], "agw": envs["agw_ratio"]},
        "single_env_steps_per_s": {"sam": envs["sam_single"], "agw": envs["agw_single"]},
        "single_env_reference_steps_per_s": {
            "sam": envs["sam_reference"],
            "agw": envs["agw_reference"],
        },
        "single_env_speedup": {"sam": envs["sam_single_ratio"], "agw": envs["agw_single_ratio"]},
        "env": envs,
        "training_steps_per_s": {k: v for k, v in train.items() if k != "surrogate_overhead"},
        "preset_seconds": walls,
        "preset_measured_alone": preset_alone(),
        "quick": quick,
    }
