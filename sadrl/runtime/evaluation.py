"""Evaluate trained models: N fresh episodes through the same SAD-RL wrapper.

Every model is evaluated on the same episode seeds (``EVAL_SEED + k`` for episode
k), so differences between models are not differences between start states. Envs in
:data:`BATCHED_EVALUATION` run all N episodes side by side, one per arena of their
native VecEnv (arena k replays the single env for seed ``EVAL_SEED + k``), however
the model was trained; the others run them one by one.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch

from sadrl.analysis.suite import adversary_table, within_episode_row
from sadrl.errors import CorruptFileError, InvalidParameterError
from sadrl.runtime.layout import ADVERSARY_FILE, EVAL_FILE, EVAL_SETTINGS_FILE
from sadrl.runtime.storage import (
    atomic_write_csv,
    atomic_write_json,
    atomic_write_parquet,
    read_json,
)
from sadrl.training.algorithms import load_model
from sadrl.training.config import TrainConfig
from sadrl.training.factory import check_env_id, make_env, make_native_vec_env
from sadrl.wrappers.recording import EpisodeRecorder

__all__ = [
    "ADVERSARY_FILE",
    "BATCHED_EVALUATION",
    "EVAL_FILE",
    "EVAL_SEED",
    "EVAL_SETTINGS_FILE",
    "WARMUP_SEED",
    "PairLog",
    "evaluate_adversaries",
    "evaluate_model",
    "evaluate_run",
    "load_run_model",
    "policy_entropy",
    "record_gif",
    "suite_from_pairs",
]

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


#: First episode seed of the warm-up episodes a learning opponent watches before it is scored.
WARMUP_SEED = 2_000_000
#: Envs evaluated batched. Both batched envs replay their single env, but the grid
#: world's committed evaluations were played one episode after another: batched, the
#: same episodes come with other random streams (the surrogate's splits, sampled
#: actions) and a learning observer shared by the arenas, so its committed deception
#: numbers would change. It joins when its reproductions are rerun on the fast path.
BATCHED_EVALUATION: frozenset[str] = frozenset({"sadrl/SharksAndMinnows-v0"})


class PairLog:
    """The (observation, action) pairs of recorded episodes, episode by episode.

    ``episode`` numbers the recorded episodes in the order the evaluation lists them;
    :meth:`arrays` returns them sorted by (episode, step), so each episode is contiguous.
    """

    def __init__(self) -> None:
        self._obs: list[np.ndarray] = []
        self._actions: list[np.ndarray] = []
        self._episode: list[np.ndarray] = []
        self._step: list[np.ndarray] = []

    def add(self, episode: np.ndarray, step: np.ndarray, obs: np.ndarray, actions: np.ndarray):
        self._episode.append(np.asarray(episode, dtype=np.int64).reshape(-1))
        self._step.append(np.asarray(step, dtype=np.int64).reshape(-1))
        self._obs.append(np.asarray(obs, dtype=np.float32).reshape(len(self._episode[-1]), -1))
        self._actions.append(np.asarray(actions).reshape(len(self._episode[-1]), -1))

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(obs, actions, episode, step)``; discrete actions come back as (N,) ints."""
        if not self._obs:
            raise InvalidParameterError("no pairs were recorded (no episodes were played)")
        episode, step = np.concatenate(self._episode), np.concatenate(self._step)
        order = np.lexsort((step, episode))
        actions = np.concatenate(self._actions)[order]
        if actions.shape[1] == 1 and np.issubdtype(actions.dtype, np.integer):
            actions = actions[:, 0]
        return np.concatenate(self._obs)[order], actions, episode[order], step[order]


def _clipped(env_space: Any, actions: np.ndarray) -> np.ndarray:
    low = getattr(env_space, "low", None)
    return actions if low is None else np.clip(actions, low, env_space.high)


def _single_env_episodes(
    model: Any, env: Any, seeds: range, deterministic: bool, pairs: PairLog | None = None
):
    """Episodes on one env, episode k from ``seeds[k]``; yields (final info, mean entropy)."""
    for k, seed in enumerate(seeds):
        obs, _ = env.reset(seed=seed)
        entropies: list[float] = []
        t = 0
        while True:
            ent = policy_entropy(model, obs)
            if ent is not None:
                entropies.append(float(ent[0]))
            action, _ = model.predict(obs, deterministic=deterministic)
            if pairs is not None:
                pairs.add([k], [t], obs, _clipped(env.action_space, np.asarray(action)))
            obs, _, terminated, truncated, info = env.step(action)
            t += 1
            if terminated or truncated:
                yield info, (float(np.mean(entropies)) if entropies else None)
                break


def _batched_episodes(
    model: Any, venv: Any, seed: int, deterministic: bool, pairs: PairLog | None = None
):
    """One episode per arena of a native VecEnv; arena k replays seed ``seed + k``."""
    episodes = venv.num_envs
    venv.seed(seed)
    finals: list[dict[str, Any] | None] = [None] * episodes
    finished = np.zeros(episodes, dtype=bool)
    entropy_sum = np.zeros(episodes)
    steps = np.zeros(episodes, dtype=np.int64)
    measured = False
    arenas = np.arange(episodes)
    obs = venv.reset()
    venv.env_method("watch", None, indices=[0])
    while not finished.all():
        ent = policy_entropy(model, obs)
        if ent is not None:
            measured = True
            entropy_sum += np.where(finished, 0.0, ent)
        actions, _ = model.predict(obs, deterministic=deterministic)
        if pairs is not None:
            live = ~finished
            clipped = _clipped(venv.action_space, np.asarray(actions))
            pairs.add(arenas[live], steps[live], obs[live], clipped[live])
        steps += ~finished
        obs, _, dones, infos = venv.step(actions)
        newly = np.flatnonzero(dones & ~finished)
        for i in newly:
            finals[i], finished[i] = infos[i], True
        if len(newly):  # a learning opponent learns only from the episodes played here
            venv.env_method("watch", ~finished, indices=[0])
    for i, info in enumerate(finals):
        yield info, (float(entropy_sum[i] / steps[i]) if measured else None)


def _attach_mode(config: TrainConfig, env: Any, model: Any) -> None:
    """A run trained with ``score_on="mode"`` is scored on its mode in evaluation too."""
    if config.score_on == "mode":
        from sadrl.training.mode import attach_mode_policy

        attach_mode_policy(env, model)


def evaluate_model(
    model: Any,
    config: TrainConfig,
    episodes: int,
    *,
    deterministic: bool = True,
    run_id: str | None = None,
    checkpoint: int | None = None,
    warmup: int = 0,
    pairs: PairLog | None = None,
) -> pd.DataFrame:
    """Run ``episodes`` episodes of ``model`` on ``config``'s wrapped env; one row each.

    Sampled actions (``deterministic=False``) draw from torch's global generator, which
    is seeded here so that an evaluation is reproducible. ``warmup`` episodes (seeds
    from :data:`WARMUP_SEED`; whole rounds of all arenas for a batched env) are played
    first on the same env and not recorded, so that a learning opponent has watched the
    agent before it is scored. ``pairs``, when given, receives every recorded step's
    (observation, action).
    """
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise InvalidParameterError(f"episodes must be an integer >= 1, got {episodes!r}")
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
    if config.env in BATCHED_EVALUATION:  # however it was trained: the same episodes
        env = make_native_vec_env(config, episodes, seed=EVAL_SEED)
        _attach_mode(config, env, model)
        rounds = -(-warmup // episodes)
        for r in range(rounds):
            for _ in _batched_episodes(model, env, WARMUP_SEED + r * episodes, deterministic):
                pass
        source = _batched_episodes(model, env, EVAL_SEED, deterministic, pairs)
    else:
        env = make_env(config)()
        _attach_mode(config, env, model)
        for _ in _single_env_episodes(
            model, env, range(WARMUP_SEED, WARMUP_SEED + warmup), deterministic
        ):
            pass
        source = _single_env_episodes(
            model, env, range(EVAL_SEED, EVAL_SEED + episodes), deterministic, pairs
        )
    try:
        for info, entropy in source:
            recorder.add(info, policy_entropy=entropy)
    finally:
        env.close()
    return recorder.to_frame()


def load_run_model(
    run_dir: Path, name: str = "model.zip", *, optimizer: bool = True
) -> tuple[TrainConfig, Any]:
    """A run folder's config and one of its saved models (CPU; ``optimizer=False``: a
    model that predicts only, loaded sooner, see :func:`~sadrl.training.load_model`).

    A damaged ``config.json`` or model, a config naming an unknown env, and a model of
    another algorithm or env are named errors (see :func:`~sadrl.training.load_model`).
    """
    run_dir = Path(run_dir)
    data = read_json(run_dir / "config.json")
    if not isinstance(data, dict):
        raise CorruptFileError(f"{run_dir / 'config.json'} is not a run config")
    try:
        config = TrainConfig.from_dict(data)
    except TypeError as err:
        raise CorruptFileError(f"{run_dir / 'config.json'} is not a run config ({err})") from None
    check_env_id(config.env)
    env = make_env(config)()
    try:
        spaces = {"observation_space": env.observation_space, "action_space": env.action_space}
    finally:
        env.close()
    return config, load_model(config.algo, run_dir / name, optimizer=optimizer, **spaces)


def evaluate_run(
    run_dir: Path | str,
    episodes: int,
    *,
    deterministic: bool = True,
    checkpoints: bool = False,
) -> Path:
    """Evaluate a finished run's final model, or every checkpoint; writes ``eval_episodes``
    and, beside it, the settings it was made with (:data:`EVAL_SETTINGS_FILE`), so that a
    sweep asking for other settings evaluates again instead of keeping it."""
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise InvalidParameterError(f"episodes must be an integer >= 1, got {episodes!r}")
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
    table = pd.concat(frames, ignore_index=True)
    if table.empty:  # never replace an evaluation with an empty one
        raise InvalidParameterError(f"no episodes were evaluated for {run_dir}")
    settings = {
        "episodes": episodes,
        "deterministic": bool(deterministic),
        "checkpoints": bool(checkpoints),
        "rows": len(table),
    }
    # the old settings go first: killed between the two writes, the table is judged alone
    (run_dir / EVAL_SETTINGS_FILE).unlink(missing_ok=True)
    path = atomic_write_parquet(run_dir / EVAL_FILE, table)
    atomic_write_json(run_dir / EVAL_SETTINGS_FILE, settings)
    return path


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


def evaluate_adversaries(
    run_dir: Path | str,
    episodes: int,
    *,
    deterministic: bool = True,
    families: Sequence[str] | None = None,
    seed: int = 0,
    write: bool = True,
) -> pd.DataFrame:
    """The suite on ``episodes`` fresh evaluation episodes of a run's final model.

    The table also has a ``per-episode surrogate`` row: SAD-RL's own surrogate (fitted and
    tested within each episode), for comparison. Written to ``adversaries.csv``.
    """
    run_dir = Path(run_dir)
    config, model = load_run_model(run_dir)
    pairs = PairLog()
    frame = evaluate_model(model, config, episodes, deterministic=deterministic, pairs=pairs)
    table = suite_from_pairs(pairs, config, families=families, epsilon=config.epsilon, seed=seed)
    table = pd.concat([table, within_episode_row(frame)], ignore_index=True)
    if write:
        atomic_write_csv(run_dir / ADVERSARY_FILE, table)
    return table


def suite_from_pairs(
    pairs: PairLog,
    config: TrainConfig,
    *,
    families: Sequence[str] | None = None,
    epsilon: float,
    seed: int,
) -> pd.DataFrame:
    """:func:`adversary_table` on recorded pairs of ``config``'s env."""
    env = make_env(config)()
    space = env.action_space
    env.close()
    n_actions = int(space.n) if hasattr(space, "n") else None
    obs, actions, episode, step = pairs.arrays()
    return adversary_table(
        obs,
        actions,
        episode,
        step,
        n_actions=n_actions,
        families=families,
        epsilon=epsilon,
        seed=seed,
    )
