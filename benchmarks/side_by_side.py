"""Side-by-side timings behind "Where the time goes now" (CHANGELOG.md), in one process.

    python -m benchmarks.side_by_side surrogate 25000 5000 3   # PPO steps, DQN steps, rounds
    python -m benchmarks.side_by_side dqn 20000 2              # steps, rounds

``surrogate``: the share of training time spent scoring episodes (as ``sadrl bench``'s
``surrogate_overhead``) for tuned PPO on Sharks and Minnows and the fast DQN path on the
grid world (the surrogate is scikit-learn's estimator, fitted through its public API).
``dqn``: training env
steps/s of naive SB3 DQN (1 env), the fast path with SB3's own update, and the fast path
with LeanDQN; same steps and seed. Run from the repository root.
"""

from __future__ import annotations

import sys
import time

import torch
from stable_baselines3 import DQN, PPO

from sadrl.bench import AGW, _FitTimer, _sad
from sadrl.experiments.agw import fast_config
from sadrl.experiments.sam import PPO_KWARGS, base_config
from sadrl.training.algorithms import LEAN_FLAG, make_model
from sadrl.training.factory import make_vec_env


def surrogate(ppo_steps: int, dqn_steps: int, rounds: int) -> None:
    """Scoring's share of training time, ``rounds`` times."""
    shares: dict[str, list[float]] = {}
    fast = fast_config(seed=0, lam=0.5, episodes=10**6)
    for _ in range(rounds):
        for name, steps in (("ppo", ppo_steps), ("dqn", dqn_steps)):
            venv = make_vec_env(base_config(seed=0, lam=0.5) if name == "ppo" else fast)
            timer = _FitTimer(venv)
            if name == "ppo":
                model = PPO("MlpPolicy", venv, seed=0, device="cpu", **PPO_KWARGS)
            else:
                model = make_model("dqn", venv, seed=0, algo_kwargs=fast.algo_kwargs)
            start = time.perf_counter()
            model.learn(steps)
            shares.setdefault(name, []).append(timer.seconds / (time.perf_counter() - start))
    for name, values in sorted(shares.items()):
        print(name, " ".join(f"{v:.4f}" for v in values))


def dqn(steps: int, rounds: int) -> None:
    """Env steps/s of naive DQN, the fast path with SB3's update and with LeanDQN."""
    fast = fast_config(seed=0, lam=0.5, episodes=10**6)
    makers = {
        "naive": lambda: DQN("MlpPolicy", _sad(AGW), seed=0, device="cpu"),
        "fast_sb3": lambda: make_model(
            "dqn", make_vec_env(fast), seed=0, algo_kwargs={**fast.algo_kwargs, LEAN_FLAG: False}
        ),
        "lean": lambda: make_model("dqn", make_vec_env(fast), seed=0, algo_kwargs=fast.algo_kwargs),
    }
    rates: dict[str, list[float]] = {}
    for _ in range(rounds):
        for name, make in makers.items():
            model = make()
            start = time.perf_counter()
            model.learn(steps)
            rates.setdefault(name, []).append(model.num_timesteps / (time.perf_counter() - start))
    for name, values in rates.items():
        mean = sum(values) / len(values)
        ratio = sum(values) / sum(rates["naive"])
        print(f"{name:9s} {mean:8.0f} steps/s  {ratio:.2f}x naive  ({len(values)} rounds)")


if __name__ == "__main__":
    torch.set_num_threads(1)
    kind, *numbers = sys.argv[1:]
    {"surrogate": surrogate, "dqn": dqn}[kind](*(int(n) for n in numbers))
