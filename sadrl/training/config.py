"""TrainConfig: everything that defines one training run; saved as ``config.json``."""

from __future__ import annotations

import dataclasses
import numbers
import re
from dataclasses import dataclass, field
from typing import Any

from sadrl.deception import (
    DECEPTION_OPTIONS,
    REWARD_KINDS,
    DeceptionConfig,
    check_cross_episode,
    check_lam,
)
from sadrl.errors import InvalidParameterError, UnknownNameError

__all__ = ["ALGO_NAMES", "RESERVED_ALGO_KWARGS", "VEC_ENVS", "TrainConfig", "check_algo_kwargs"]

#: The torch devices a model may train on.
DEVICE_PATTERN = re.compile(r"cpu|cuda(:\d+)?|mps|auto")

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
    memory: int = field(
        default=0, metadata=_help("fit the surrogate on the previous K episodes' pairs too")
    )
    memory_pairs: int = field(
        default=10_000, metadata=_help("at most this many remembered pairs per fit")
    )
    target_accuracy: float | None = field(
        default=None, metadata=_help("adaptive lambda: the accuracy it holds the agent at")
    )
    lam_lr: float = field(default=0.05, metadata=_help("adaptive lambda's step size"))
    lam_max: float = field(default=1.0, metadata=_help("adaptive lambda's upper bound"))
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
    device: str = field(
        default="cpu", metadata=_help("torch device of the model: cpu, cuda, cuda:N, mps or auto")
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
        check_lam(self.lam, self.reward)
        check_cross_episode(self)
        for name in ("epsilon",):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or value < 0:
                raise InvalidParameterError(f"{name} must be a number >= 0, got {value!r}")
        if not isinstance(self.val_fraction, (int, float)) or not 0 < self.val_fraction < 1:
            raise InvalidParameterError(
                f"val_fraction must be in (0, 1), got {self.val_fraction!r}"
            )
        if self.horizon is not None and (
            isinstance(self.horizon, bool) or not isinstance(self.horizon, int) or self.horizon < 1
        ):
            raise InvalidParameterError(f"horizon must be a positive integer, got {self.horizon!r}")
        for name in ("env_kwargs", "algo_kwargs"):
            if not isinstance(getattr(self, name), dict):
                raise InvalidParameterError(f"{name} must be a JSON object (a dict)")
        check_algo_kwargs(self.algo_kwargs)
        if not isinstance(self.device, str) or not DEVICE_PATTERN.fullmatch(self.device):
            raise InvalidParameterError(
                f"device must be cpu, cuda, cuda:N, mps or auto, got {self.device!r}"
            )

    @property
    def deception(self) -> DeceptionConfig:
        """The run's SAD-RL options as the one object every wrapper form takes (its fields
        are this config's fields of the same names: a new option is a
        :class:`DeceptionConfig` field plus a field here, which is also its flag)."""
        return DeceptionConfig(**{name: getattr(self, name) for name in DECEPTION_OPTIONS})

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


#: Keys that sadrl sets itself: the seed is ``TrainConfig.seed`` and models run on the CPU.
RESERVED_ALGO_KWARGS: dict[str, str] = {
    "seed": "use the config's seed (--seed)",
    "device": "use the config's device (--device)",
    "env": "the env is built from the config",
    "policy": "the policy follows the observation space",
    "verbose": "sadrl sets it",
}
#: SB3 hyperparameters that must be positive integers
_POSITIVE_INTS = (
    "buffer_size",
    "batch_size",
    "n_steps",
    "n_epochs",
    "target_update_interval",
)
#: SB3 hyperparameters that must be numbers (a string would fail deep inside training)
_NUMBERS = (
    "learning_rate",
    "gamma",
    "gae_lambda",
    "tau",
    "ent_coef",
    "vf_coef",
    "max_grad_norm",
    "clip_range",
    "exploration_fraction",
    "exploration_initial_eps",
    "exploration_final_eps",
    "learning_starts",
)


def check_algo_kwargs(kwargs: dict[str, Any]) -> None:
    """Raise :class:`InvalidParameterError` for algorithm arguments that SB3 would reject
    late (mid-training) or that sadrl sets itself. Unknown names are caught when the
    model is built, before training (see :func:`sadrl.training.run.train`)."""
    for key, why in RESERVED_ALGO_KWARGS.items():
        if key in kwargs:
            raise InvalidParameterError(f"algo_kwargs may not set {key!r}: {why}")
    for key in _POSITIVE_INTS:
        value = kwargs.get(key)
        if value is not None and (
            isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1
        ):
            raise InvalidParameterError(
                f"algo_kwargs {key!r} must be an integer >= 1, got {value!r}"
            )
    for key in _NUMBERS:
        value = kwargs.get(key)
        if value is not None and (isinstance(value, bool) or not isinstance(value, numbers.Real)):
            raise InvalidParameterError(f"algo_kwargs {key!r} must be a number, got {value!r}")
    policy_kwargs = kwargs.get("policy_kwargs")
    if policy_kwargs is not None:
        if not isinstance(policy_kwargs, dict):
            raise InvalidParameterError("algo_kwargs 'policy_kwargs' must be a JSON object")
        arch = policy_kwargs.get("net_arch")
        if arch is not None and not _valid_net_arch(arch):
            raise InvalidParameterError(
                f"policy_kwargs 'net_arch' must be a list of layer sizes (or a dict of them "
                f"for 'pi'/'vf'/'qf'), got {arch!r}"
            )


def _valid_net_arch(arch: Any) -> bool:
    def sizes(x: Any) -> bool:
        return isinstance(x, list) and all(
            isinstance(n, int) and not isinstance(n, bool) and n >= 1 for n in x
        )

    if isinstance(arch, dict):
        return all(k in ("pi", "vf", "qf") and sizes(v) for k, v in arch.items())
    return sizes(arch)
