"""Resume checkpoints (``checkpoint_every``): a run killed part-way goes on from its last one.

A resume checkpoint holds everything that decides the rest of a run, taken at a rollout
boundary (SB3's ``on_rollout_start``: after a ``train()`` and before the next step, where
nothing of a rollout is half done):

- the SB3 model (``model.save``: weights, optimizer, ``num_timesteps``,
  ``_episode_num``, ``_n_calls``, the schedules' progress, ``_last_obs``...) and, for
  off-policy algorithms, the replay buffer (``save_replay_buffer``);
- the training VecEnv's state, every layer's attributes pickled together: the sub-envs
  with their ``np_random`` and mid-episode state, the deception scorers (random streams,
  memory, adaptive λ) and their episode buffers, the monitors, ``VecNormalize``'s
  statistics;
- the model's action space (its own random stream, which SB3's ``load`` reseeds);
- Python's, numpy's and torch's global random states;
- the episodes recorded so far, the callbacks' counters, the model snapshots
  (``checkpoints/``) written so far, and the training seconds spent.

Checkpoints live beside the run folder, in ``.NAME.resume/`` (as its claim and temporary
folders do), so that a run folder that exists stays a finished one. Each is a folder
``ep<episodes>/`` whose ``state.pkl`` is written last (atomically): one without it is
incomplete and ignored. After a new one is complete the older ones are removed.
"""

from __future__ import annotations

import pickle
import random
import re
import shutil
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecEnvWrapper

from sadrl.errors import CorruptFileError
from sadrl.runtime.storage import atomic_write_pickle

__all__ = [
    "RESUME_VERSION",
    "ResumeCheckpoints",
    "ResumeWarning",
    "discard_resume",
    "env_state",
    "latest_resume",
    "load_resume",
    "random_states",
    "restore_env",
    "restore_random_states",
    "resume_folder",
    "write_resume",
]

#: The layout of ``state.pkl``; a checkpoint of another layout is not resumed from.
RESUME_VERSION = 1
STATE_FILE = "state.pkl"
MODEL_FILE = "model.zip"
BUFFER_FILE = "replay_buffer.pkl"
SNAPSHOTS = "checkpoints"
_NAME = re.compile(r"ep(\d{9})")


class ResumeWarning(UserWarning):
    """A resume checkpoint that does not read back: the run starts from the beginning."""


def resume_folder(out: Path | str) -> Path:
    """Where the resume checkpoints of the run folder ``out`` live: ``.NAME.resume/`` beside it."""
    out = Path(out)
    return out.parent / f".{out.name}.resume"


def discard_resume(out: Path | str) -> None:
    """Remove the resume checkpoints of ``out`` (its run finished, or they are unusable)."""
    shutil.rmtree(resume_folder(out), ignore_errors=True)


def _layers(venv: VecEnv) -> list[VecEnv]:
    """The VecEnv and every VecEnv it wraps, outermost first."""
    layers = [venv]
    while isinstance(layers[-1], VecEnvWrapper):
        layers.append(layers[-1].venv)
    return layers


def _mode_policies(layers: list[VecEnv]) -> set[int]:
    """The ids of the mode policies (``score_on="mode"``) handed to the scorers: closures
    over the live model, not state: left out, and attached again to the loaded model."""
    scorers: list[Any] = []
    for layer in layers:
        if hasattr(layer, "scorer"):
            scorers.append(layer.scorer)
        if isinstance(layer, DummyVecEnv):
            for env in layer.envs:
                inner: Any = env
                while inner is not None:
                    if hasattr(inner, "scorer"):
                        scorers.append(inner.scorer)
                    inner = getattr(inner, "env", None)
    return {id(s.mode_policy) for s in scorers if getattr(s, "mode_policy", None) is not None}


class _EnvPickler(pickle.Pickler):
    """Pickles the layers' attributes with each reference to a layer as its position (the
    loaded attributes go back into the same objects) and the mode policies as None."""

    def __init__(self, file: Any, layers: list[VecEnv]) -> None:
        super().__init__(file, protocol=pickle.HIGHEST_PROTOCOL)
        self._layers = {id(layer): k for k, layer in enumerate(layers)}
        self._modes = _mode_policies(layers)

    def persistent_id(self, obj: Any) -> Any:
        if id(obj) in self._layers:
            return ("layer", self._layers[id(obj)])
        if id(obj) in self._modes:
            return ("mode",)
        return None


class _EnvUnpickler(pickle.Unpickler):
    def __init__(self, file: Any, layers: list[VecEnv]) -> None:
        super().__init__(file)
        self._layers = layers

    def persistent_load(self, pid: Any) -> Any:
        if pid[0] == "layer":
            return self._layers[pid[1]]
        return None  # a mode policy: attached again to the loaded model


#: VecEnvWrapper's map of its class's members: made from the class, and not picklable.
_DERIVED = ("class_attributes",)


def env_state(venv: VecEnv, model: BaseAlgorithm) -> bytes:
    """The state of the training VecEnv ``venv`` and of ``model``'s spaces, as bytes."""
    import io

    layers = _layers(venv)
    state = {
        "layers": [
            {k: v for k, v in layer.__dict__.items() if k not in _DERIVED} for layer in layers
        ],
        "types": [type(layer).__qualname__ for layer in layers],
        # the model's own spaces (with their random streams): SB3's load reseeds them
        "spaces": (model.observation_space, model.action_space),
    }
    buffer = io.BytesIO()
    _EnvPickler(buffer, layers).dump(state)
    return buffer.getvalue()


def restore_env(venv: VecEnv, model: BaseAlgorithm, data: bytes) -> None:
    """Put an :func:`env_state` back into ``venv`` (built from the same config) and
    ``model`` (loaded with it): each layer keeps its identity and takes its saved
    attributes; the sub-envs of a ``DummyVecEnv`` are the saved ones."""
    import io

    layers = _layers(venv)
    state = _EnvUnpickler(io.BytesIO(data), layers).load()
    if state["types"] != [type(layer).__qualname__ for layer in layers]:
        raise CorruptFileError(
            f"the checkpoint's env layers are {state['types']}, this run's "
            f"{[type(layer).__qualname__ for layer in layers]}"
        )
    for layer, attributes in zip(layers, state["layers"], strict=True):
        if isinstance(layer, DummyVecEnv):
            for env in layer.envs:  # the fresh ones, replaced by the saved ones
                env.close()
        layer.__dict__.update(attributes)
    model.observation_space, model.action_space = state["spaces"]


def random_states() -> dict[str, Any]:
    """Python's, numpy's and torch's global random states (CUDA's too once it is in use)."""
    in_use = th.cuda.is_available() and th.cuda.is_initialized()
    cuda = th.cuda.get_rng_state_all() if in_use else None
    return {
        "python": random.getstate(),
        "numpy": np.random.get_state(),
        "torch": th.get_rng_state(),
        "cuda": cuda,
    }


def restore_random_states(states: dict[str, Any]) -> None:
    """Put back :func:`random_states`."""
    random.setstate(states["python"])
    np.random.set_state(states["numpy"])
    th.set_rng_state(states["torch"])
    if states.get("cuda") is not None and th.cuda.is_available():
        th.cuda.set_rng_state_all(states["cuda"])


def write_resume(
    root: Path,
    model: BaseAlgorithm,
    venv: VecEnv,
    *,
    episodes: int,
    state: dict[str, Any],
    snapshots: Path | None = None,
) -> Path:
    """Write a checkpoint ``root/ep<episodes>/`` (``state``: the caller's part, e.g. the
    recorded rows and counters) and remove the older ones; returns its folder."""
    folder = root / f"ep{episodes:09d}"
    if folder.exists():  # an incomplete one of a killed attempt
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    model.save(folder / MODEL_FILE)
    if getattr(model, "replay_buffer", None) is not None:
        model.save_replay_buffer(folder / BUFFER_FILE)  # type: ignore[attr-defined]
    if snapshots is not None and snapshots.is_dir():
        shutil.copytree(snapshots, folder / SNAPSHOTS)
    full = {
        **state,
        "version": RESUME_VERSION,
        "episodes": episodes,
        "env": env_state(venv, model),
        "random": random_states(),
    }
    atomic_write_pickle(folder / STATE_FILE, full)  # last: the checkpoint is complete
    for other in root.iterdir():
        if other != folder:
            shutil.rmtree(other, ignore_errors=True) if other.is_dir() else other.unlink()
    return folder


def latest_resume(out: Path | str) -> Path | None:
    """The newest complete checkpoint of the run folder ``out``, or None."""
    root = resume_folder(out)
    if not root.is_dir():
        return None
    found = [p for p in root.iterdir() if _NAME.fullmatch(p.name) and (p / STATE_FILE).is_file()]
    return max(found, key=lambda p: p.name) if found else None


def load_resume(folder: Path) -> dict[str, Any] | None:
    """The state of checkpoint ``folder``, or None (with a :class:`ResumeWarning`) when it
    does not read back or was written by another layout: the run then starts afresh."""
    try:
        state = pickle.loads((folder / STATE_FILE).read_bytes())
        if not isinstance(state, dict) or state.get("version") != RESUME_VERSION:
            raise ValueError(f"not a version {RESUME_VERSION} checkpoint")
        if not (folder / MODEL_FILE).is_file():
            raise ValueError(f"{MODEL_FILE} is missing")
    except Exception as err:  # a damaged pickle raises many kinds of error
        warnings.warn(
            f"the resume checkpoint {folder} does not read back ({err}); the run starts from "
            "the beginning",
            ResumeWarning,
            stacklevel=2,
        )
        return None
    return state


class ResumeCheckpoints(BaseCallback):
    """Calls ``write()`` at the first rollout boundary after every ``every`` more episodes
    (over all sub-envs): DQN's come every ``train_freq`` steps, PPO's every ``n_steps``.

    ``episodes``: those already finished (a resumed run's), from which the marks go on.
    """

    def __init__(self, every: int, write: Callable[[], None], episodes: int = 0) -> None:
        super().__init__(0)
        self.every = every
        self.write = write
        self.episodes = episodes
        self.written = episodes // every * every  # the last mark a checkpoint covers

    def _on_step(self) -> bool:
        self.episodes += int(sum(self.locals.get("dones", ())))
        return True

    def _on_rollout_start(self) -> None:
        if self.episodes >= self.written + self.every:
            self.write()
            self.written = self.episodes // self.every * self.every
