"""Per-episode surrogate fits, timed on each tree path with the same real episodes.

    python -m benchmarks.tree_fits 25000 20000 7   # PPO steps, DQN steps, rounds

Collects the episodes a short training run scores (tuned PPO on Sharks and Minnows, the
fast DQN path on the grid world; λ = 0.5, seed 0), then times ``fit_predict`` on their
training and held-out parts for each tree path of ``benchmarks.side_by_side.TREE_PATHS``,
and ``fit_score`` (the one compiled call that also splits, converts and counts) on the
whole episodes, alternating the paths within each round and keeping each path's best
round. It checks that the paths predict the same values, bit for bit, and that the one
call counts the hits those predictions give. Run from the repository root.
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
from sadrl.deception import surrogate_accuracy
from sadrl.experiments.agw import fast_config
from sadrl.experiments.sam import PPO_KWARGS, base_config
from sadrl.training.algorithms import make_model
from sadrl.training.factory import make_vec_env

#: (template, observations, actions, perm, n_val, seed, discrete, epsilon) of one episode
Episode = tuple[Any, np.ndarray, np.ndarray, np.ndarray, int, int, bool, float]
#: (template, x_train, y_train, x_val, seed): the fit_predict call of the general path
Fit = tuple[Any, np.ndarray, np.ndarray, np.ndarray, int]


def collect(ppo_steps: int, dqn_steps: int) -> dict[str, list[Episode]]:
    """Every episode two short runs score, as ``score_episode`` hands it to ``fit_score``."""
    episodes: dict[str, list[Episode]] = {"sam": [], "agw": []}
    real = surrogates.fit_score
    domain = "sam"

    def spy(template: Any, obs: Any, actions: Any, perm: Any, n_val: int, **kw: Any) -> Any:
        episodes[domain].append(
            (template, obs.copy(), actions.copy(), perm.copy(), n_val, kw["seed"],
             kw["discrete"], kw["epsilon"])
        )  # fmt: skip
        return real(template, obs, actions, perm, n_val, **kw)

    import sadrl.deception as deception

    deception.fit_score = spy  # type: ignore[assignment]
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
        deception.fit_score = real  # type: ignore[assignment]
    return episodes


def _split(episode: Episode) -> Fit:
    """The general path's fit_predict arguments for ``episode``."""
    template, obs, actions, perm, n_val, seed, _, _ = episode
    train, val = np.sort(perm[n_val:]), np.sort(perm[:n_val])
    return template, obs[train], actions[train], obs[val], seed


def _run(fits: list[Fit]) -> tuple[float, list[np.ndarray]]:
    start = time.perf_counter()
    out = [surrogates.fit_predict(t, x, y, v, seed=s) for t, x, y, v, s in fits]
    return time.perf_counter() - start, out


def _one_call(episodes: list[Episode]) -> tuple[float, list[int | None]]:
    start = time.perf_counter()
    out = [
        surrogates.fit_score(t, o, a, p, n, seed=s, discrete=d, epsilon=e)
        for t, o, a, p, n, s, d, e in episodes
    ]
    return time.perf_counter() - start, out


def main(ppo_steps: int, dqn_steps: int, rounds: int) -> None:
    for domain, episodes in collect(ppo_steps, dqn_steps).items():
        cases = [_split(e) for e in episodes]
        sizes = np.array([len(x) for _, x, _, _, _ in cases])
        print(f"{domain}: {len(cases)} fits, training pairs median {np.median(sizes):.0f}")
        best: dict[str, float] = {}
        outputs: dict[str, list[np.ndarray]] = {}
        hits: list[int | None] = []
        for _ in range(rounds):
            for path, (on, compiled) in TREE_PATHS.items():
                fast_tree.set_enabled(on)
                fast_tree.set_compiled(compiled)
                seconds, outputs[path] = _run(cases)
                best[path] = min(best.get(path, np.inf), seconds)
            fast_tree.set_enabled(None)
            fast_tree.set_compiled(None)
            seconds, hits = _one_call(episodes)
            best["one call"] = min(best.get("one call", np.inf), seconds)
        same = all(
            all(a.tobytes() == b.tobytes() for a, b in zip(out, outputs["sklearn"], strict=True))
            for out in outputs.values()
        )
        counted = [
            surrogate_accuracy(pred, e[2][np.sort(e[3][: e[4]])], discrete=e[6], epsilon=e[7])
            for pred, e in zip(outputs["sklearn"], episodes, strict=True)
        ]
        same_count = all(
            h is not None and h / e[4] == c for h, e, c in zip(hits, episodes, counted, strict=True)
        )
        for path, seconds in best.items():
            ratio = best["sklearn"] / seconds
            print(f"  {path:9s} {seconds / len(cases) * 1e6:7.1f} us per fit  {ratio:.2f}x")
        print(f"  identical predictions on every path: {same}")
        print(f"  the one call counts the same accuracy: {same_count}")


if __name__ == "__main__":
    torch.set_num_threads(1)
    main(*(int(n) for n in sys.argv[1:4]))
