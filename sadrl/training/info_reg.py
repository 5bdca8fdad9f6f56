"""``info-reg`` (Strouse et al. 2018) as a term of PPO's policy loss: InfoRegPPO.

PPO's loss is ``policy_loss + ent_coef · (−mean entropy) + vf_coef · value_loss``. While
it trains, InfoRegPPO has the policy report ``ent_coef · entropy − β · KL`` as the
entropy, with the coefficient set to 1, so the loss SB3 minimises is exactly PPO's plus
β · mean KL(π(·|s, g*) ‖ mean over the candidates g of π(·|s, g)) — with gradients
through both sides, as in the authors' code. The policy is re-queried with each decoy in
the real goal's place through the env's declared goal swap
(:func:`sadrl.objectives.goal_swap`). Outside ``train`` the model is SB3's PPO, saved
and loaded as one. Discrete actions only; PPO only (DQN has no policy loss).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import PPO

from sadrl.errors import IncompatibleSpaceError, InvalidParameterError
from sadrl.objectives import goal_swap

__all__ = ["InfoRegPPO", "goal_kl"]

_TINY = 1e-8


def goal_kl(probs: list[th.Tensor]) -> th.Tensor:
    """KL(probs[0] ‖ mean of probs) per state: ``probs[0]`` with the real goal, the rest
    with each other candidate as the goal, (B, A) each (the torch form of
    :func:`sadrl.objectives.info_reg_kl`)."""
    p = probs[0]
    q = th.stack(probs, dim=1).mean(dim=1)
    return (p * (th.log(p + _TINY) - th.log(q + _TINY))).sum(dim=-1)


class InfoRegPPO(PPO):
    """SB3's PPO with β · KL(π(·|s, g*) ‖ mean_g π(·|s, g)) in its policy loss.

    ``info_reg_beta`` is β. The env (sub-env 0, or a batched env's own) must declare a
    goal swap and ``params`` with its decoys, as ``sadrl/DecoyGridWorld-v0`` does.
    ``train/info_reg_kl`` is logged with SB3's other training scalars.
    """

    def __init__(self, *args: Any, info_reg_beta: float = 1.0, **kwargs: Any) -> None:
        self.info_reg_beta = float(info_reg_beta)
        super().__init__(*args, **kwargs)
        if not isinstance(self.action_space, spaces.Discrete):
            raise IncompatibleSpaceError("info-reg needs a Discrete action space")
        self._swap, self._params = _declared_swap(self.env)

    def _kl(self, obs: th.Tensor) -> th.Tensor:
        """The per-state KL of a minibatch of observations (differentiable)."""
        rows = obs.detach().cpu().numpy()
        probs = [self.policy.get_distribution(obs).distribution.probs]
        for k in range(self._params.decoys):
            other = th.as_tensor(self._swap(rows, k, self._params), device=obs.device)
            probs.append(self.policy.get_distribution(other).distribution.probs)
        return goal_kl(probs)

    def train(self) -> None:
        """One PPO update with the KL term in the loss (see the module docstring)."""
        evaluate = self.policy.evaluate_actions
        scale, beta, seen = float(self.ent_coef), self.info_reg_beta, []

        def with_kl(obs: th.Tensor, actions: th.Tensor) -> tuple[th.Tensor, ...]:
            values, log_prob, entropy = evaluate(obs, actions)
            kl = self._kl(obs)
            seen.append(float(kl.mean().detach()))
            return values, log_prob, scale * entropy - beta * kl

        self.policy.evaluate_actions = with_kl  # type: ignore[method-assign]
        self.ent_coef = 1.0
        try:
            super().train()
        finally:
            del self.policy.evaluate_actions
            self.ent_coef = scale
        if seen:
            self.logger.record("train/info_reg_kl", float(np.mean(seen)))

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_swap", "_params", "info_reg_beta"]


def _declared_swap(env: Any) -> tuple[Any, Any]:
    if env is None:
        raise InvalidParameterError("InfoRegPPO needs its env to read the goal swap from")
    metadata = env.get_attr("metadata", indices=[0])[0] or {}
    params = env.get_attr("params", indices=[0])[0]
    if not getattr(params, "decoys", 0):
        raise InvalidParameterError("objective='info-reg' needs an env with decoy goals")
    return goal_swap(metadata), params
