"""Information regularisation (Strouse, Kleiman-Weiner, Tenenbaum, Botvinick & Schwab
2018): the per-state KL(π(·|s, g*) ‖ mean over the candidates g of π(·|s, g)), the policy
re-queried with each candidate in the real goal's place (a uniform goal prior, as in
their code). It is zero whenever the policy does not read the goal, deterministic or
not: it pays for hiding, not for noise.

The numpy form here states the quantity (and tests it); PPO's loss uses the torch form in
:mod:`sadrl.training.info_reg`. ``goal_swap`` reads an env's declared swap
(``metadata["sadrl_goal_swap"]``, "module:function" of ``function(obs, k, params)``: the
observations with decoy slot ``k`` and the real goal exchanged).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from sadrl.errors import InvalidParameterError

__all__ = ["goal_swap", "info_reg_kl"]


def info_reg_kl(real: np.ndarray, by_candidate: np.ndarray) -> np.ndarray:
    """KL(real ‖ mean over candidates) per state, in nats.

    ``real``: (N, A) action probabilities with the real goal; ``by_candidate``: (N, C, A)
    with each of the C candidates (the real one among them) as the goal.
    """
    p = np.asarray(real, dtype=np.float64)
    q = np.asarray(by_candidate, dtype=np.float64).mean(axis=1)
    if p.shape != q.shape:
        raise InvalidParameterError(f"shapes {p.shape} and {q.shape} do not match")
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = np.where(p > 0, p * (np.log(p) - np.log(q)), 0.0)
    return terms.sum(axis=1)


def goal_swap(metadata: Mapping[str, Any]) -> Callable[..., Any]:
    """The env's declared goal swap (imported); an error where it declares none."""
    target = metadata.get("sadrl_goal_swap")
    if target is None:
        raise InvalidParameterError("this env declares no goal swap (metadata['sadrl_goal_swap'])")
    module, _, name = str(target).partition(":")
    return getattr(importlib.import_module(module), name)
