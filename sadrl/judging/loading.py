"""What ``sadrl judge`` loads: an SB3 model file (its algorithm read from the file) or
a sadrl run folder (its config and final model, the env built with its keywords)."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

import gymnasium as gym

from sadrl.errors import CorruptFileError, InvalidParameterError

__all__ = ["detect_algo", "load_model_file", "load_run"]


def detect_algo(path: Path | str) -> str:
    """The SB3 algorithm of a saved model (``ppo``, ``dqn``, ...), read from the policy
    class recorded in the zip's ``data`` (PPO and A2C share one: PPO's file records its
    ``clip_range``)."""
    from sadrl.training.algorithms import ALGORITHMS

    path = Path(path)
    if not path.is_file():
        raise CorruptFileError(f"model file {path} is missing")
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data"))
    except (zipfile.BadZipFile, KeyError, OSError, json.JSONDecodeError) as err:
        raise CorruptFileError(f"{path} is not a Stable-Baselines3 model ({err})") from None
    module = str(data.get("policy_class", {}).get("__module__", ""))
    parts = module.split(".")
    algo = parts[1] if len(parts) > 2 and parts[0] == "stable_baselines3" else ""
    if algo == "common":  # the actor-critic policy PPO and A2C share: PPO clips
        algo = "ppo" if "clip_range" in data else "a2c"
    if algo not in ALGORITHMS:
        raise InvalidParameterError(
            f"cannot tell the algorithm of {path} (policy module {module!r}); give --algo"
        )
    return algo


def load_model_file(path: Path | str, env: gym.Env, algo: str | None = None) -> Any:
    """An SB3 model from ``path`` for ``env`` (CPU, to predict only: no optimizer is
    built); a model whose spaces differ from the env's is an
    :class:`~sadrl.errors.IncompatibleSpaceError`."""
    from sadrl.judging.core import check_spaces
    from sadrl.training.algorithms import load_model

    model = load_model(algo or detect_algo(path), path, optimizer=False)
    check_spaces(model, env)
    return model


def load_run(run_dir: Path | str) -> tuple[Any, gym.Env]:
    """A sadrl run folder's final model (to predict only) and its env (``gym.make`` of
    the run's env id and keywords, a learning opponent made fresh where the keywords ask
    for one)."""
    from sadrl.adversaries.learning import with_opponent
    from sadrl.runtime.evaluation import load_run_model

    config, model = load_run_model(Path(run_dir), optimizer=False)
    env = gym.make(config.env, **with_opponent(config.env, dict(config.env_kwargs)))
    return model, env
