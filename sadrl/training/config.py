"""TrainConfig: everything that defines one training run; saved as ``config.json``."""

from __future__ import annotations

import copy
import dataclasses
import numbers
import re
from dataclasses import dataclass, field
from typing import Any

from sadrl.deception import DECEPTION_OPTIONS, DeceptionConfig
from sadrl.errors import InvalidParameterError, UnknownNameError

__all__ = [
    "ALGO_NAMES",
    "RESERVED_ALGO_KWARGS",
    "VEC_ENVS",
    "TrainConfig",
    "check_algo_kwargs",
    "check_device",
]

#: The torch devices a model may train on.
DEVICE_PATTERN = re.compile(r"cpu|cuda(:\d+)?|mps|auto")

ALGO_NAMES: tuple[str, ...] = ("dqn", "ppo", "a2c", "sac", "td3")
VEC_ENVS: tuple[str, ...] = ("dummy", "native")


def _help(text: str) -> dict[str, str]:
    return {"help": text}


#: λ of a config that names none (a TrainConfig's default)
DEFAULT_LAM = 0.5


@dataclass(frozen=True)
class TrainConfig:
    """One training run: environment, algorithm, SAD-RL settings, budget and seed.

    A plain dataclass: the SAD-RL settings are one
    :class:`~sadrl.deception.DeceptionConfig`, ``deception``
    (``TrainConfig(deception=DeceptionConfig(lam=0.8))``). :meth:`from_flat` builds one
    from flat settings, the deception options among the others
    (``TrainConfig.from_flat(env=..., lam=0.8)``), as the CLI, config files and
    ``config.json`` give them; ``to_dict`` writes them flat; each option reads as a
    property (``config.lam``) and :meth:`replace` changes it. A new wrapper option is a
    :class:`DeceptionConfig` field (which is also its flag), its property here, and the
    code that uses it.
    """

    env: str = field(default="CartPole-v1", metadata=_help("Gymnasium environment id"))
    algo: str = field(default="ppo", metadata=_help(f"RL algorithm, one of {ALGO_NAMES}"))
    timesteps: int = field(default=10_000, metadata=_help("environment steps to train for"))
    episodes: int | None = field(
        default=None, metadata=_help("stop after this many episodes (timesteps is then a cap)")
    )
    seed: int = field(default=0, metadata=_help("seed of env, surrogate and torch"))
    n_envs: int = field(default=1, metadata=_help("number of parallel envs (DummyVecEnv)"))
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
    checkpoint_every: int | None = field(
        default=None,
        metadata=_help(
            "write a resume checkpoint every this many episodes (0 or none: off); a killed "
            "run started again goes on from its last one"
        ),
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
    deception: DeceptionConfig = field(
        default_factory=lambda: DeceptionConfig(lam=DEFAULT_LAM),
        metadata=_help("the SAD-RL options (its fields are flags of their own)"),
    )

    def __post_init__(self) -> None:
        if not isinstance(self.deception, DeceptionConfig):
            raise InvalidParameterError(
                f"deception must be a DeceptionConfig, got {type(self.deception).__name__}"
            )
        surrogate = self.deception.surrogate
        if surrogate is not None and not isinstance(surrogate, str):
            raise InvalidParameterError(
                "a run's surrogate is a preset name (config.json is JSON); pass an estimator "
                "to the wrappers directly"
            )
        if self.algo not in ALGO_NAMES:
            raise UnknownNameError(
                f"unknown algorithm {self.algo!r}; choose one of {', '.join(ALGO_NAMES)}"
            )
        seed = self.seed
        if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
            # numpy's and gymnasium's seeds are integers >= 0; a run seeds env + rank
            raise InvalidParameterError(f"seed must be an integer >= 0, got {self.seed!r}")
        for name in ("timesteps", "n_envs"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InvalidParameterError(f"{name} must be a positive integer, got {value!r}")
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
        every = self.checkpoint_every
        if every is not None and (
            isinstance(every, bool) or not isinstance(every, numbers.Integral) or every < 0
        ):
            raise InvalidParameterError(
                f"checkpoint_every must be an integer >= 0 (episodes; 0: off), got {every!r}"
            )
        if self.episodes is not None and (
            isinstance(self.episodes, bool)
            or not isinstance(self.episodes, int)
            or self.episodes < 1
        ):
            raise InvalidParameterError(
                f"episodes must be a positive integer, got {self.episodes!r}"
            )
        for name in ("env_kwargs", "algo_kwargs"):
            if not isinstance(getattr(self, name), dict):
                raise InvalidParameterError(f"{name} must be a JSON object (a dict)")
        check_algo_kwargs(self.algo_kwargs)
        inexact = [k for k in ("use_sde", "act_per_episode") if self.algo_kwargs.get(k)]
        if self.checkpoint_every and inexact:
            # gSDE's noise matrix and LeanDQN's per-episode networks are not in a checkpoint
            raise InvalidParameterError(
                f"checkpoint_every cannot resume {inexact[0]} runs exactly (its state is not "
                "saved): leave one of them out"
            )
        if self.deception.objective == "info-reg" and self.algo != "ppo":
            raise InvalidParameterError(
                f"objective='info-reg' is a term of PPO's policy loss: PPO only, not {self.algo}"
            )
        if self.deception.objective == "info-reg" and self.init_model is not None:
            raise InvalidParameterError("objective='info-reg' trains a fresh model (no init_model)")
        if not isinstance(self.device, str) or not DEVICE_PATTERN.fullmatch(self.device):
            raise InvalidParameterError(
                f"device must be cpu, cuda, cuda:N, mps or auto, got {self.device!r}"
            )

    # The deception options, read through ``deception`` (written out, so that IDEs
    # and type checkers see them; tests check that every option has one).
    @property
    def lam(self) -> float:
        """``deception.lam``: λ, the deception weight."""
        return self.deception.lam

    @property
    def reward(self) -> str:
        """``deception.reward``: the terminal reward: paper, task-timed or additive."""
        return self.deception.reward

    @property
    def epsilon(self) -> float:
        """``deception.epsilon``: equation 2's tolerance for continuous actions."""
        return self.deception.epsilon

    @property
    def val_fraction(self) -> float:
        """``deception.val_fraction``: the held-out share of each episode."""
        return self.deception.val_fraction

    @property
    def horizon(self) -> int | None:
        """``deception.horizon``: H (None: the env's step limit)."""
        return self.deception.horizon

    @property
    def memory(self) -> int:
        """``deception.memory``: episodes the surrogate remembers (0: the paper's split)."""
        return self.deception.memory

    @property
    def memory_pairs(self) -> int:
        """``deception.memory_pairs``: the most remembered pairs in one fit."""
        return self.deception.memory_pairs

    @property
    def target_accuracy(self) -> float | None:
        """``deception.target_accuracy``: adaptive λ's target (None: λ fixed)."""
        return self.deception.target_accuracy

    @property
    def lam_lr(self) -> float:
        """``deception.lam_lr``: adaptive λ's step size."""
        return self.deception.lam_lr

    @property
    def lam_max(self) -> float:
        """``deception.lam_max``: adaptive λ's upper bound."""
        return self.deception.lam_max

    @property
    def surrogate(self) -> str | None:
        """``deception.surrogate``: the surrogate preset (None: by action space)."""
        return self.deception.surrogate

    @property
    def objective(self) -> str:
        """``deception.objective``: sad, ambiguity, exaggeration or info-reg."""
        return self.deception.objective

    @property
    def score_on(self) -> str:
        """``deception.score_on``: the surrogate's actions, taken or the policy's mode."""
        return self.deception.score_on

    @property
    def beta(self) -> float:
        """``deception.beta``: the weight of the ambiguity, exaggeration or info-reg term."""
        return self.deception.beta

    @classmethod
    def flag_fields(cls) -> list[dataclasses.Field[Any]]:
        """Every setting a user gives, flat: this config's fields with ``deception``
        replaced by the :class:`DeceptionConfig` options (the CLI's flags, a config file's
        keys, ``to_dict``'s keys)."""
        own = [f for f in dataclasses.fields(cls) if f.name != "deception"]
        options = {f.name: f for f in dataclasses.fields(DeceptionConfig)}
        return own + [options[name] for name in DECEPTION_OPTIONS]

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict, the deception options flat among the other settings."""
        data = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        data.pop("deception")
        data |= {name: getattr(self.deception, name) for name in DECEPTION_OPTIONS}
        return copy.deepcopy(data)

    @classmethod
    def from_flat(cls, **fields: Any) -> TrainConfig:
        """A config from flat settings, as the CLI, config files and ``config.json`` give
        them: this config's fields and the deception options side by side (applied on
        top of ``deception`` when that is given too, else of the default
        :class:`DeceptionConfig`)."""
        options = {name: fields.pop(name) for name in DECEPTION_OPTIONS if name in fields}
        deception = fields.pop("deception", None)
        if deception is None:
            deception = DeceptionConfig(lam=options.pop("lam", DEFAULT_LAM), **options)
        elif options:
            if not isinstance(deception, DeceptionConfig):
                raise InvalidParameterError("deception must be a DeceptionConfig")
            deception = dataclasses.replace(deception, **options)
        return cls(deception=deception, **fields)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainConfig:
        """Rebuild a config saved with :meth:`to_dict` (unknown keys are an error)."""
        names = {f.name for f in cls.flag_fields()}
        unknown = set(data) - names
        if unknown:
            raise InvalidParameterError(f"unknown config keys: {sorted(unknown)}")
        return cls.from_flat(**data)

    def replace(self, **changes: Any) -> TrainConfig:
        """A copy with some settings changed, deception options among them (they change
        ``deception``)."""
        options = {name: changes.pop(name) for name in DECEPTION_OPTIONS if name in changes}
        deception = changes.pop("deception", self.deception)
        if options:
            deception = dataclasses.replace(deception, **options)
        return dataclasses.replace(self, deception=deception, **changes)


def check_device(device: str) -> None:
    """Raise :class:`InvalidParameterError` unless torch on this machine can use
    ``device`` (``auto`` always can): SB3 quietly trains on the CPU when CUDA is not
    available, and the run would record ``"cuda"``.

    Checked where a run starts (:func:`~sadrl.training.train`, and ``sadrl sweep``
    before a local sweep), not when a config is made: a config may be written on one
    machine for another (a cluster node with a GPU).
    """
    import torch

    kind, _, index = device.partition(":")
    if kind == "cuda":
        if not torch.cuda.is_available():
            raise InvalidParameterError(
                f"device {device!r} is not available: this torch ({torch.__version__}) sees "
                "no CUDA device; use --device cpu (or auto)"
            )
        count = torch.cuda.device_count()
        if index and int(index) >= count:
            raise InvalidParameterError(
                f"device {device!r} is not available: torch sees {count} CUDA device(s) "
                f"(cuda:0 to cuda:{count - 1}); use one of them or --device cpu"
            )
    elif kind == "mps" and not torch.backends.mps.is_available():
        raise InvalidParameterError(
            f"device {device!r} is not available: this torch sees no MPS device; use "
            "--device cpu (or auto)"
        )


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
