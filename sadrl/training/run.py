"""train(): one run from a TrainConfig to a finished run folder.

The folder is built under a temporary name next to its destination and renamed at
the end, so a run folder that exists is complete: ``config.json``,
``episodes.parquet`` (one row per training episode) and ``model.zip``.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import torch

from sadrl.errors import OutputError
from sadrl.io import atomic_write_json
from sadrl.recording import EpisodeRecorder
from sadrl.training.algorithms import check_algo_space, make_model
from sadrl.training.callbacks import SadrlCallback
from sadrl.training.config import TrainConfig
from sadrl.training.factory import make_vec_env

__all__ = ["RUN_FILES", "is_finished_run", "run_name", "train"]

RUN_FILES: tuple[str, ...] = ("config.json", "episodes.parquet", "model.zip")


def run_name(config: TrainConfig) -> str:
    """``<env>__<algo>__lam<λ>__seed<s>``, safe as a folder name."""
    env = config.env.replace("/", "-")
    return f"{env}__{config.algo}__lam{config.lam:g}__seed{config.seed}"


def is_finished_run(path: Path | str) -> bool:
    """True when ``path`` is a complete run folder."""
    path = Path(path)
    return all((path / name).is_file() for name in RUN_FILES)


def _check_destination(out: Path) -> None:
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise OutputError(f"{out} already exists and is not empty; refusing to overwrite it")


def _temporary_folder(out: Path) -> Path:
    for stale in out.parent.glob(f".{out.name}.tmp-*"):
        shutil.rmtree(stale, ignore_errors=True)
    tmp = out.parent / f".{out.name}.tmp-{os.getpid()}"
    try:
        tmp.mkdir(parents=True)
    except OSError as err:
        raise OutputError(f"cannot write to {out.parent}: {err.strerror or err}") from None
    return tmp


def train(config: TrainConfig, out: Path | str, *, progress_bar: bool = False) -> Path:
    """Train ``config`` and leave a complete run folder at ``out``; returns its path.

    Raises :class:`OutputError` if ``out`` holds anything already (nothing is
    overwritten) or cannot be written, and the library's named errors for a bad config
    before any training starts.
    """
    out = Path(out)
    _check_destination(out)
    torch.set_num_threads(1)
    venv = make_vec_env(config)
    check_algo_space(config.algo, venv.action_space)
    tmp = _temporary_folder(out)
    try:
        atomic_write_json(tmp / "config.json", config.to_dict())
        recorder = EpisodeRecorder(
            run_id=out.name, env=config.env, algo=config.algo, lam=config.lam, seed=config.seed
        )
        model = make_model(config.algo, venv, seed=config.seed, algo_kwargs=config.algo_kwargs)
        model.learn(
            total_timesteps=config.timesteps,
            callback=SadrlCallback(recorder, max_episodes=config.episodes),
            progress_bar=progress_bar,
        )
        model.save(tmp / "model.zip")
        recorder.write(tmp / "episodes.parquet")
        _check_destination(out)
        if out.exists():
            out.rmdir()
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    finally:
        venv.close()
    return out
