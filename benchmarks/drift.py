"""How much a grid-world agent's policy changes within a training episode, per path.

Trains the paper preset's DQN runs on the named training paths
(``sadrl.experiments.agw.PATHS``) with a probe that changes nothing in training: at
every action it also asks the Q-network of the episode's start (as
``act_per_episode`` keeps it) for its greedy action. An episode's *drift* is the share of
its steps, from learning's start on, at which the current network's greedy action
differs from that one (both computed with the same batched kernel, so that rounding
cannot count as drift); ε-random steps count too (the greedy action there is what the
policy would have done). Also reported: the gradient updates between an episode's first
and last action.

    python -m benchmarks.drift --paths paper fast --lams 0 0.8 --seeds 0 1 \\
        --csv results/bench/drift.csv

Prints one row per run (mean over the final 10 % of its episodes, and over all).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch as th

from sadrl.experiments.agw import PATHS, PRESETS, configs
from sadrl.runtime.storage import atomic_write_text
from sadrl.training.callbacks import SadrlCallback
from sadrl.training.factory import make_vec_env
from sadrl.training.fast_dqn import LeanDQN, _batched_forward, _mlp_layers

__all__ = ["DriftProbe", "drift_run", "main"]


class DriftProbe(LeanDQN):
    """LeanDQN that acts as configured and tallies, per env and episode, the steps at
    which the episode-start network's greedy action differs from the current one's."""

    def _setup_model(self) -> None:
        super()._setup_model()
        self.episode_drift: list[tuple[float, int]] = []  # (share, updates in episode)
        self._differ: np.ndarray | None = None
        self._steps: np.ndarray | None = None
        self._updates_at_start: np.ndarray | None = None

    def _store_transition(
        self,
        replay_buffer: Any,
        buffer_action: Any,
        new_obs: Any,
        reward: Any,
        dones: np.ndarray,
        infos: Any,
    ) -> None:
        super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)
        done = np.asarray(dones, dtype=bool)
        if self._steps is not None:
            for i in np.flatnonzero(done & (self._steps > 0)):
                updates = self._n_updates - int(self._updates_at_start[i])
                self.episode_drift.append((self._differ[i] / self._steps[i], updates))
            self._differ[done], self._steps[done] = 0, 0
        if self._episode_fresh is not None:
            self._episode_fresh |= done

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = False,
    ) -> Any:
        if not deterministic and isinstance(observation, np.ndarray) and observation.ndim == 2:
            n = len(observation)
            if self._steps is None or len(self._steps) != n:
                self._differ, self._steps = np.zeros(n), np.zeros(n)
                self._updates_at_start = np.full(n, self._n_updates)
            if self._episode_fresh is None:
                self._episode_fresh = np.ones(n, dtype=bool)
            # an episode's updates count from the network its first action used
            self._updates_at_start[self._episode_fresh] = self._n_updates
            with th.no_grad():
                obs = th.as_tensor(observation)
                start = _batched_forward(obs, self._episode_policy(n)).argmax(dim=1)
                layers = [
                    (w.expand(n, *w.shape), b.expand(n, *b.shape))
                    for w, b in ((m.weight, m.bias) for m in _mlp_layers(self.q_net) or [])
                ]
                now = _batched_forward(obs, layers).argmax(dim=1)  # the same kernel
            self._differ += (start != now).numpy()
            self._steps += 1
        return super().predict(observation, state, episode_start, deterministic)


def drift_run(path: str, lam: float, seed: int, episodes: int) -> dict[str, float]:
    """Train one run of the paper preset on ``path`` with the probe; its drift figures."""
    preset = replace(PRESETS["paper"], path=path, lams=(lam,), seeds=(seed,), episodes=episodes)
    (config,) = configs(preset)
    th.set_num_threads(1)
    venv = make_vec_env(config)
    kwargs = dict(config.algo_kwargs)
    model = DriftProbe("MlpPolicy", venv, seed=seed, device="cpu", verbose=0, **kwargs)
    model.learn(config.timesteps, callback=SadrlCallback(max_episodes=episodes))
    rows = np.array(model.episode_drift, dtype=float).reshape(-1, 2)
    final = rows[int(0.9 * len(rows)) :]
    return {
        "path": path,
        "lam": lam,
        "seed": seed,
        "episodes_scored": len(rows),
        "drift_final": float(final[:, 0].mean()),
        "drift_all": float(rows[:, 0].mean()),
        "updates_per_episode_final": float(final[:, 1].mean()),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--paths", nargs="+", default=["paper", "fast"], choices=list(PATHS))
    parser.add_argument("--lams", nargs="+", type=float, default=[0.0, 0.8])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0])
    parser.add_argument("--episodes", type=int, default=PRESETS["paper"].episodes)
    parser.add_argument("--csv", type=Path)
    args = parser.parse_args(argv)
    rows = []
    for path in args.paths:
        for lam in args.lams:
            for seed in args.seeds:
                rows.append(drift_run(path, lam, seed, args.episodes))
                print(
                    " ".join(
                        f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}"
                        for k, v in rows[-1].items()
                    ),
                    flush=True,
                )
    table = pd.DataFrame(rows)
    if args.csv:
        atomic_write_text(args.csv, table.to_csv(index=False, float_format="%.4f"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
