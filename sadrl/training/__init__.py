"""Training: run configs, the env factory, SB3 algorithms, callbacks and run folders."""

from __future__ import annotations

from sadrl.training.callbacks import SadrlCallback
from sadrl.training.config import TrainConfig
from sadrl.training.factory import make_env, make_vec_env
from sadrl.training.run import run_name, train

__all__ = ["SadrlCallback", "TrainConfig", "make_env", "make_vec_env", "run_name", "train"]
