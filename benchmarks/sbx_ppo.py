"""PPO throughput on Sharks and Minnows, Stable-Baselines3 against its JAX twin sbx.

Both train on the same env pipeline (32 native arenas, SAD-RL VecEnv wrapper at
λ = 0.5, reward normalisation) with sadrl's SaM PPO settings, alternating twice,
after a 4096-step warm-up (which holds sbx's JIT compilation). sbx is an optional
backend, so this runs in an environment that has it:

    python -m venv .venv-sbx && .venv-sbx/bin/pip install -c constraints.txt torch==2.13.0
    .venv-sbx/bin/pip install -c constraints.txt sbx-rl -e .
    .venv-sbx/bin/python benchmarks/sbx_ppo.py 100000
"""

from __future__ import annotations

import json
import sys
import time

import torch
from sbx import PPO as SbxPPO
from stable_baselines3 import PPO as Sb3PPO

from sadrl.experiments.sam import PPO_KWARGS, base_config
from sadrl.training.factory import make_vec_env


def main(steps: int) -> dict[str, float]:
    """Steps/s of each backend, measured twice in alternation."""
    torch.set_num_threads(1)
    config = base_config(seed=0, lam=0.5)
    rates: dict[str, float] = {}
    for name, cls in (
        ("sb3", Sb3PPO),
        ("sbx", SbxPPO),
        ("sb3_again", Sb3PPO),
        ("sbx_again", SbxPPO),
    ):
        model = cls("MlpPolicy", make_vec_env(config), seed=0, **PPO_KWARGS)
        model.learn(4096)
        start = time.perf_counter()
        model.learn(steps, reset_num_timesteps=False)
        rates[name] = steps / (time.perf_counter() - start)
    return rates


if __name__ == "__main__":
    print(json.dumps(main(int(sys.argv[1]) if len(sys.argv) > 1 else 100_000)))
