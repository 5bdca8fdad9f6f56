"""Evaluate trained models: N fresh episodes through the same SAD-RL wrapper.

Every model is evaluated on the same episode seeds (``EVAL_SEED + k`` for episode
k), so differences between models are not differences between start states. Envs
with a native batched VecEnv run all N episodes side by side, one per arena.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch

from sadrl.io import atomic_write_parquet, read_json
from sadrl.recording import EpisodeRecorder
from sadrl.training.algorithms import ALGORITHMS
from sadrl.training.config import TrainConfig
from sadrl.training.factory import make_env, make_native_vec_env

__all__ = [
    "EVAL_FILE",
    "EVAL_SEED",
    "evaluate_model",
    "evaluate_run",
    "load_run_model",
    "policy_entropy",
    "record_gif",
]

EVAL_FILE = "eval_episodes.parquet"
#: First episode seed of every evaluation (far from the training seeds).
EVAL_SEED = 1_000_000


def policy_entropy(model: Any, obs: np.ndarray) -> np.ndarray | None:
    """Entropy of the policy's action distribution at each observation (None if it has none).

    Defined for SB3's stochastic policies (PPO, A2C: ``get_distribution``); DQN's greedy
    policy and scripted policies have none.
    """
    policy = getattr(model, "policy", None)
    if policy is None or not hasattr(policy, "get_distribution"):
        return None
    with torch.no_grad():
        tensor, _ = policy.obs_to_tensor(obs)
        entropy = policy.get_distribution(tensor).entropy()
    return entropy.cpu().numpy().reshape(-1)


def _single_env_episodes(model: Any, config: TrainConfig, episodes: int, deterministic: bool):
    env = make_env(config)()
    try:
        for k in range(episodes):
            obs, _ = env.reset(seed=EVAL_SEED + k)
            entropies: list[float] = []
            while True:
                ent = policy_entropy(model, obs)
                if ent is not None:
                    entropies.append(float(ent[0]))
                action, _ = model.predict(obs, deterministic=deterministic)
                obs, _, terminated, truncated, info = env.step(action)
                if terminated or truncated:
                    yield info, (float(np.mean(entropies)) if entropies else None)
                    break
    finally:
        env.close()


def _batched_episodes(model: Any, config: TrainConfig, episodes: int, deterministic: bool):
    """One episode per arena of the native VecEnv; arena k replays seed EVAL_SEED + k."""
    venv = make_native_vec_env(config, episodes, seed=EVAL_SEED)
    finals: list[dict[str, Any] | None] = [None] * episodes
    finished = np.zeros(episodes, dtype=bool)
    entropy_sum = np.zeros(episodes)
    steps = np.zeros(episodes)
    measured = False
    obs = venv.reset()
    try:
        while not finished.all():
            ent = policy_entropy(model, obs)
            if ent is not None:
                measured = True
                entropy_sum += np.where(finished, 0.0, ent)
            steps += ~finished
            actions, _ = model.predict(obs, deterministic=deterministic)
            obs, _, dones, infos = venv.step(actions)
            for i in np.flatnonzero(dones & ~finished):
                finals[i], finished[i] = infos[i], True
    finally:
        venv.close()
    for i, info in enumerate(finals):
        yield info, (float(entropy_sum[i] / steps[i]) if measured else None)


def evaluate_model(
    model: Any,
    config: TrainConfig,
    episodes: int,
    *,
    deterministic: bool = True,
    run_id: str | None = None,
    checkpoint: int | None = None,
) -> pd.DataFrame:
    """Run ``episodes`` episodes of ``model`` on ``config``'s wrapped env; one row each.

    Sampled actions (``deterministic=False``) draw from torch's global generator, which
    is seeded here so that an evaluation is reproducible.
    """
    if not deterministic:
        torch.manual_seed(EVAL_SEED + (checkpoint or 0))
    recorder = EpisodeRecorder(
        run_id=run_id,
        env=config.env,
        algo=config.algo,
        lam=config.lam,
        seed=config.seed,
        phase="eval",
        checkpoint=checkpoint,
    )
    source = _batched_episodes if config.vec_env == "native" else _single_env_episodes
    for info, entropy in source(model, config, episodes, deterministic):
        recorder.add(info, policy_entropy=entropy)
    return recorder.to_frame()


def load_run_model(run_dir: Path, name: str = "model.zip") -> tuple[TrainConfig, Any]:
    """A run folder's config and one of its saved models (CPU)."""
    config = TrainConfig.from_dict(read_json(run_dir / "config.json"))
    return config, ALGORITHMS[config.algo][0].load(run_dir / name, device="cpu")


def evaluate_run(
    run_dir: Path | str,
    episodes: int,
    *,
    deterministic: bool = True,
    checkpoints: bool = False,
) -> Path:
    """Evaluate a finished run's final model, or every checkpoint; writes ``eval_episodes``."""
    torch.set_num_threads(1)
    run_dir = Path(run_dir)
    names = ["model.zip"]
    if checkpoints:
        names = sorted(p.relative_to(run_dir).as_posix() for p in run_dir.glob("checkpoints/*.zip"))
    frames = []
    for name in names:
        config, model = load_run_model(run_dir, name)
        match = re.search(r"ckpt(\d+)", name)
        frames.append(
            evaluate_model(
                model,
                config,
                episodes,
                deterministic=deterministic,
                run_id=run_dir.name,
                checkpoint=int(match.group(1)) if match else None,
            )
        )
    return atomic_write_parquet(run_dir / EVAL_FILE, pd.concat(frames, ignore_index=True))


def record_gif(
    run_dir: Path | str, path: Path | str, *, seed: int = EVAL_SEED, fps: float = 8
) -> Path:
    """Play one episode of a run's final model with ``rgb_array`` rendering; save a GIF."""
    from sadrl.rendering import save_gif

    run_dir = Path(run_dir)
    config, model = load_run_model(run_dir)
    env = make_env(config, render_mode="rgb_array")()
    obs, _ = env.reset(seed=seed)
    frames = [env.render()]
    while True:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, _ = env.step(action)
        frames.append(env.render())
        if terminated or truncated:
            break
    env.close()
    return save_gif(frames, path, fps=fps)
