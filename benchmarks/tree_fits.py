"""Per-episode surrogate fits, timed on each tree path with the same real episodes.

    python -m benchmarks.tree_fits 25000 20000 7   # PPO steps, DQN steps, rounds

Collects the fits a short training run makes (tuned PPO on Sharks and Minnows, the
fast DQN path on the grid world; λ = 0.5, seed 0), then times ``fit_predict`` on them
for each tree path of ``benchmarks.side_by_side.TREE_PATHS``, alternating the paths
within each round and keeping each path's best round. It also checks that the paths
predict the same values, bit for bit. Run from the repository root.
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO

from benchmarks.side_by_side import TREE_PATHS
from sadrl import fast_tree, surrogates
from sadrl.experiments.agw import fast_config
from sadrl.experiments.sam import PPO_KWARGS, base_config
from sadrl.training.algorithms import make_model
from sadrl.training.factory import make_vec_env

Fit = tuple[Any, np.ndarray, np.ndarray, np.ndarray, int]


def collect(ppo_steps: int, dqn_steps: int) -> dict[str, list[Fit]]:
    """The (template, x_train, y_train, x_val, seed) of every fit of two short runs."""
    fits: dict[str, list[Fit]] = {"sam": [], "agw": []}
    real = surrogates.fit_predict
    domain = "sam"

    def spy(template: Any, x_train: Any, y_train: Any, x_val: Any, *, seed: int) -> Any:
        fits[domain].append((template, x_train.copy(), np.copy(y_train), x_val.copy(), seed))
        return real(template, x_train, y_train, x_val, seed=seed)

    import sadrl.deception as deception

    deception.fit_predict = spy  # type: ignore[assignment]
    try:
        PPO(
            "MlpPolicy",
            make_vec_env(base_config(seed=0, lam=0.5)),
            seed=0,
            device="cpu",
            **PPO_KWARGS,
        ).learn(ppo_steps)
        domain = "agw"
        fast = fast_config(seed=0, lam=0.5, episodes=10**6)
        make_model("dqn", make_vec_env(fast), seed=0, algo_kwargs=fast.algo_kwargs).learn(dqn_steps)
    finally:
        deception.fit_predict = real  # type: ignore[assignment]
    return fits


def _run(fits: list[Fit]) -> tuple[float, list[np.ndarray]]:
    start = time.perf_counter()
    out = [surrogates.fit_predict(t, x, y, v, seed=s) for t, x, y, v, s in fits]
    return time.perf_counter() - start, out


def main(ppo_steps: int, dqn_steps: int, rounds: int) -> None:
    fits = collect(ppo_steps, dqn_steps)
    for domain, cases in fits.items():
        sizes = np.array([len(x) for _, x, _, _, _ in cases])
        print(f"{domain}: {len(cases)} fits, training pairs median {np.median(sizes):.0f}")
        best: dict[str, float] = {}
        outputs: dict[str, list[np.ndarray]] = {}
        for _ in range(rounds):
            for path, (on, compiled) in TREE_PATHS.items():
                fast_tree.set_enabled(on)
                fast_tree.set_compiled(compiled)
                seconds, outputs[path] = _run(cases)
                best[path] = min(best.get(path, np.inf), seconds)
        fast_tree.set_enabled(None)
        fast_tree.set_compiled(None)
        same = all(
            all(a.tobytes() == b.tobytes() for a, b in zip(out, outputs["sklearn"], strict=True))
            for out in outputs.values()
        )
        for path, seconds in best.items():
            ratio = best["sklearn"] / seconds
            print(f"  {path:9s} {seconds / len(cases) * 1e6:7.1f} us per fit  {ratio:.2f}x")
        print(f"  identical predictions on every path: {same}")


if __name__ == "__main__":
    torch.set_num_threads(1)
    main(*(int(n) for n in sys.argv[1:4]))
