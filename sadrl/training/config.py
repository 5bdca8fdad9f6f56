"""TrainConfig: everything that defines one training run; saved as ``config.json``."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from sadrl.deception import REWARD_KINDS
from sadrl.errors import InvalidParameterError, UnknownNameError

__all__ = ["ALGO_NAMES", "VEC_ENVS", "TrainConfig"]

ALGO_NAMES: tuple[str, ...] = ("dqn", "ppo", "a2c", "sac", "td3")
VEC_ENVS: tuple[str, ...] = ("dummy", "native")


def _help(text: str) -> dict[str, str]:
    return {"help": text}


@dataclass(frozen=True)
class TrainConfig:
    """One training run: environment, algorithm, SAD-RL settings, budget and seed."""

    env: str = field(default="CartPole-v1", metadata=_help("Gymnasium environment id"))
    algo: str = field(default="ppo", metadata=_help(f"RL algorithm, one of {ALGO_NAMES}"))
    lam: float = field(default=0.5, metadata=_help("deception weight lambda"))
    surrogate: str | None = field(
        default=None, metadata=_help("surrogate preset (default: by action space)")
    )
    reward: str = field(
        default="paper", metadata=_help("terminal reward: paper, task-timed or additive")
    )
    timesteps: int = field(default=10_000, metadata=_help("environment steps to train for"))
    episodes: int | None = field(
        default=None, metadata=_help("stop after this many episodes (timesteps is then a cap)")
    )
    seed: int = field(default=0, metadata=_help("seed of env, surrogate and torch"))
    n_envs: int = field(default=1, metadata=_help("number of parallel envs (DummyVecEnv)"))
    epsilon: float = field(default=0.5, metadata=_help("equation-2 tolerance, continuous"))
    val_fraction: float = field(default=0.3, metadata=_help("held-out share of each episode"))
    horizon: int | None = field(default=None, metadata=_help("H (default: the env's limit)"))
    vec_env: str = field(
        default="dummy", metadata=_help("dummy (DummyVecEnv) or native (the env's batched VecEnv)")
    )
    normalize_reward: bool = field(
        default=False, metadata=_help("scale rewards by a running return std (VecNormalize)")
    )
    init_model: str | None = field(
        default=None, metadata=_help("continue training from this saved model.zip")
    )
    checkpoints: int = field(
        default=0, metadata=_help("save this many checkpoints, evenly spaced in episodes")
    )
    env_kwargs: dict[str, Any] = field(
        default_factory=dict, metadata=_help("keyword arguments for gymnasium.make")
    )
    algo_kwargs: dict[str, Any] = field(
        default_factory=dict, metadata=_help("hyperparameters passed to the SB3 algorithm")
    )

    def __post_init__(self) -> None:
        if self.algo not in ALGO_NAMES:
            raise UnknownNameError(
                f"unknown algorithm {self.algo!r}; choose one of {', '.join(ALGO_NAMES)}"
            )
        for name in ("timesteps", "n_envs"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InvalidParameterError(f"{name} must be a positive integer, got {value!r}")
        if self.reward not in REWARD_KINDS:
            raise InvalidParameterError(
                f"reward must be one of {', '.join(REWARD_KINDS)}, got {self.reward!r}"
            )
        if self.vec_env not in VEC_ENVS:
            raise UnknownNameError(f"vec_env must be one of {VEC_ENVS}, got {self.vec_env!r}")
        if self.checkpoints and self.episodes is None:
            raise InvalidParameterError("checkpoints are spaced in episodes: set episodes too")
        if (
            isinstance(self.checkpoints, bool)
            or not isinstance(self.checkpoints, int)
            or (self.checkpoints < 0)
        ):
            raise InvalidParameterError(f"checkpoints must be >= 0, got {self.checkpoints!r}")
        if self.episodes is not None and (
            isinstance(self.episodes, bool)
            or not isinstance(self.episodes, int)
            or self.episodes < 1
        ):
            raise InvalidParameterError(
                f"episodes must be a positive integer, got {self.episodes!r}"
            )
        if not isinstance(self.lam, (int, float)) or not math.isfinite(self.lam):
            raise InvalidParameterError(f"lam must be a finite number, got {self.lam!r}")

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainConfig:
        """Rebuild a config saved with :meth:`to_dict` (unknown keys are an error)."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(data) - names
        if unknown:
            raise InvalidParameterError(f"unknown config keys: {sorted(unknown)}")
        return cls(**data)

    def replace(self, **changes: Any) -> TrainConfig:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)
