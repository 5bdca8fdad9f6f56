"""The SB3 algorithms sadrl trains, their action-space needs, and model construction."""

from __future__ import annotations

import copy
import pickle
import zipfile
from pathlib import Path
from typing import Any

from gymnasium import spaces
from stable_baselines3 import A2C, DQN, PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecEnv

from sadrl.errors import (
    CorruptFileError,
    IncompatibleSpaceError,
    InvalidParameterError,
    UnknownNameError,
)

__all__ = [
    "ALGORITHMS",
    "LEAN_FLAG",
    "PredictOnlyOptimizer",
    "check_algo_space",
    "load_model",
    "make_model",
]

#: name -> (SB3 class, action-space types it supports)
ALGORITHMS: dict[str, tuple[type[BaseAlgorithm], tuple[type[spaces.Space], ...]]] = {
    "dqn": (DQN, (spaces.Discrete,)),
    "ppo": (PPO, (spaces.Discrete, spaces.Box)),
    "a2c": (A2C, (spaces.Discrete, spaces.Box)),
    "sac": (SAC, (spaces.Box,)),
    "td3": (TD3, (spaces.Box,)),
}


#: ``algo_kwargs`` key of the lean DQN update (:mod:`sadrl.training.fast_dqn`), on by
#: default: SB3's DQN with the same updates and draws, less work per update, saved as
#: SB3's DQN, so runs keep their names and numbers. ``False`` trains with SB3's update.
LEAN_FLAG = "lean_update"


def _algo_class(algo: str, kwargs: dict[str, Any]) -> type[BaseAlgorithm]:
    """The class for ``algo``, popping :data:`LEAN_FLAG` from ``kwargs``."""
    lean = kwargs.pop(LEAN_FLAG, None)
    if lean is not None and algo != "dqn":
        raise InvalidParameterError(f"{LEAN_FLAG} is a dqn option, not one of {algo}")
    if lean is not None and not isinstance(lean, bool):
        raise InvalidParameterError(f"{LEAN_FLAG} must be true or false, got {lean!r}")
    if algo != "dqn" or lean is False:
        from sadrl.training.fast_dqn import EPISODE_POLICY_FLAG

        if EPISODE_POLICY_FLAG in kwargs:
            raise InvalidParameterError(
                f"{EPISODE_POLICY_FLAG} is an option of dqn's lean update, not of "
                f"{algo}{' with ' + LEAN_FLAG + ' false' if algo == 'dqn' else ''}"
            )
        return ALGORITHMS[algo][0]
    from sadrl.training.fast_dqn import LeanDQN

    return LeanDQN


def check_algo_space(algo: str, action_space: spaces.Space) -> None:
    """Raise a named error if ``algo`` is unknown or cannot act in ``action_space``."""
    if algo not in ALGORITHMS:
        raise UnknownNameError(f"unknown algorithm {algo!r}; choose one of {', '.join(ALGORITHMS)}")
    kinds = ALGORITHMS[algo][1]
    if not isinstance(action_space, kinds):
        names = " or ".join(k.__name__ for k in kinds)
        raise IncompatibleSpaceError(
            f"{algo} needs a {names} action space; this env has {action_space}"
        )


def make_model(
    algo: str,
    env: VecEnv,
    *,
    seed: int,
    algo_kwargs: dict[str, Any] | None = None,
    device: str = "cpu",
    info_reg_beta: float | None = None,
) -> BaseAlgorithm:
    """Build an SB3 model on ``device`` with SB3's defaults overridden by ``algo_kwargs``
    (``dqn`` builds a :class:`~sadrl.training.fast_dqn.LeanDQN` unless :data:`LEAN_FLAG`
    is false; ``ppo`` with ``info_reg_beta`` an
    :class:`~sadrl.training.info_reg.InfoRegPPO`)."""
    check_algo_space(algo, env.action_space)
    policy = "MultiInputPolicy" if isinstance(env.observation_space, spaces.Dict) else "MlpPolicy"
    # a deep copy: SB3 writes into policy_kwargs, which would change the caller's config
    kwargs = copy.deepcopy(algo_kwargs or {})
    cls = _algo_class(algo, kwargs)
    if info_reg_beta is not None:
        if algo != "ppo":
            raise InvalidParameterError("objective='info-reg' is a term of PPO's loss: PPO only")
        from sadrl.training.info_reg import InfoRegPPO

        cls, kwargs = InfoRegPPO, {**kwargs, "info_reg_beta": info_reg_beta}
    try:
        return cls(policy, env, seed=seed, device=device, verbose=0, **kwargs)
    except (TypeError, ValueError, KeyError, AssertionError) as err:
        raise InvalidParameterError(f"{algo} rejected the algorithm arguments: {err}") from None


class PredictOnlyOptimizer:
    """The optimizer of a model loaded to predict only (``load_model(optimizer=False)``):
    building torch's Adam imports ``torch._dynamo`` (about 2 s, once a process), which
    predicting never needs. It takes the saved optimizer state and drops it; stepping it
    is an :class:`~sadrl.errors.InvalidParameterError`."""

    def __init__(self, params: Any, **kwargs: Any) -> None:
        self.param_groups: list[dict[str, Any]] = [{"params": list(params), **kwargs}]

    def load_state_dict(self, state: dict[str, Any], strict: bool = True) -> None:
        """Drop the saved state: this model does not learn."""

    def state_dict(self) -> dict[str, Any]:
        """No state: this model does not learn."""
        return {}

    def zero_grad(self, set_to_none: bool = True) -> None:
        self.step()

    def step(self, closure: Any = None) -> None:
        raise InvalidParameterError(
            "this model was loaded to predict only (load_model(optimizer=False)); "
            "load it with its optimizer to train it"
        )


def _predict_only(path: Path) -> dict[str, Any]:
    """``custom_objects`` for SB3's ``load``: the saved policy keywords with
    :class:`PredictOnlyOptimizer` as the optimizer class."""
    from stable_baselines3.common.save_util import json_to_data

    with zipfile.ZipFile(path) as archive:
        data = json_to_data(archive.read("data").decode())
    policy_kwargs = dict(data.get("policy_kwargs") or {})
    return {"policy_kwargs": policy_kwargs | {"optimizer_class": PredictOnlyOptimizer}}


def load_model(
    algo: str,
    path: Path | str,
    *,
    env: VecEnv | None = None,
    observation_space: spaces.Space | None = None,
    action_space: spaces.Space | None = None,
    device: str = "cpu",
    optimizer: bool = True,
    **kwargs: Any,
) -> BaseAlgorithm:
    """Load a saved ``algo`` model on ``device``, with named errors for what can go wrong.

    A missing, empty or damaged file is a :class:`CorruptFileError`; a model of another
    algorithm, or one whose spaces differ from ``env``'s (or the given spaces), an
    :class:`IncompatibleSpaceError`. ``optimizer=False`` loads a model that predicts
    only (the same weights and actions; its optimizer a :class:`PredictOnlyOptimizer`),
    about 2 s sooner in a process that has not built a torch optimizer yet.
    """
    path = Path(path)
    if algo not in ALGORITHMS:
        raise UnknownNameError(f"unknown algorithm {algo!r}; choose one of {', '.join(ALGORITHMS)}")
    if not isinstance(optimizer, bool):
        raise InvalidParameterError(f"optimizer must be true or false, got {optimizer!r}")
    if not path.is_file():
        raise CorruptFileError(f"model file {path} is missing")
    if path.stat().st_size == 0:
        raise CorruptFileError(f"model file {path} is empty")
    cls = _algo_class(algo, kwargs)
    try:
        if not optimizer:
            kwargs["custom_objects"] = _predict_only(path) | kwargs.get("custom_objects", {})
            if algo == "dqn" and cls is not ALGORITHMS["dqn"][0]:
                from sadrl.training.fast_dqn import EPISODE_POLICY_FLAG

                # a training diagnostic that needs the lean update's Adam: off, the
                # greedy actions are SB3's (the same network, the same numbers)
                kwargs.setdefault(EPISODE_POLICY_FLAG, False)
        model = cls.load(path, env=env, device=device, **kwargs)
    except (zipfile.BadZipFile, EOFError, OSError, pickle.UnpicklingError) as err:
        raise CorruptFileError(f"model file {path} is damaged or not a model ({err})") from None
    except (ValueError, KeyError, TypeError, AttributeError, RuntimeError) as err:
        raise IncompatibleSpaceError(
            f"{path} is not a {algo} model for this env ({type(err).__name__}: {err})"
        ) from None
    if not isinstance(model, cls):
        raise IncompatibleSpaceError(f"{path} is not a {algo} model")
    for name, space in (("observation", observation_space), ("action", action_space)):
        if space is not None and getattr(model, f"{name}_space") != space:
            raise IncompatibleSpaceError(
                f"{path} was trained on another env: its {name} space "
                f"{getattr(model, f'{name}_space')} differs from {space}"
            )
    return model
