"""The policies the judge plays: one adapter for SB3 models, callables and torch modules,
and the noise-matched copy of a policy (the control of every opacity number).

Each adapter answers, for one observation, the policy's **mode** (its deterministic
action: argmax or mean) and a **sampled** action (a draw from its own distribution). A
policy without a distribution of its own (a callable, a torch module, SB3's DQN, whose
``deterministic=False`` is training exploration, not a policy) samples its mode, and
says so with ``stochastic = False``.

The noise-matched copy (:class:`NoisyPolicy`) is the mode plus noise of one level:
for Discrete actions a uniformly random action with probability ``level``, for Box
actions Gaussian noise of std ``level`` (per dimension), clipped to the bounds. The
judge's levels: for Discrete actions the probability at which the copy's entropy per
state equals the policy's mean entropy per visited state (:func:`mixing_level`); for
Box actions the policy's own std (:func:`policy_std`). The memory study's control,
which matches one agent's noise to *another* agent's episodes, bisects on the
episodes' empirical action entropy instead (:func:`match_level`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from gymnasium import spaces

from sadrl.errors import IncompatibleSpaceError, InvalidParameterError

__all__ = [
    "JudgedPolicy",
    "NoisyPolicy",
    "as_policy",
    "match_level",
    "mixing_entropy",
    "mixing_level",
    "policy_std",
]


def _is_sb3(policy: Any) -> bool:
    return hasattr(policy, "predict") and hasattr(policy, "policy")


def _is_torch_module(policy: Any) -> bool:
    torch = __import__("sys").modules.get("torch")
    return torch is not None and isinstance(policy, torch.nn.Module)


class JudgedPolicy:
    """One policy as the judge plays it: ``mode(obs)`` and ``sample(obs)`` of one
    observation each; ``stochastic`` says whether ``sample`` differs from ``mode``."""

    def __init__(
        self,
        mode: Callable[[np.ndarray], Any],
        sample: Callable[[np.ndarray], Any] | None,
        *,
        kind: str,
        std: np.ndarray | None = None,
        reseed: Callable[[int], None] | None = None,
        entropy: Callable[[np.ndarray], np.ndarray] | None = None,
        batched: bool = False,
    ) -> None:
        self._mode = mode
        self._sample = sample
        self.kind = kind
        self.stochastic = sample is not None
        #: the Box policy's per-dimension std (None: no Gaussian std known)
        self.std = std
        self._reseed = reseed
        #: per-state entropy (nats) of the policy's distribution at a batch of
        #: observations, where it has one
        self.entropy = entropy
        #: ``mode`` and ``sample`` also act on a batch of observations (SB3 models)
        self.batched = batched

    def mode(self, obs: np.ndarray) -> Any:
        """The deterministic action at ``obs``."""
        return self._mode(obs)

    def sample(self, obs: np.ndarray) -> Any:
        """A draw from the policy's own distribution at ``obs`` (its mode if it has none)."""
        return self._mode(obs) if self._sample is None else self._sample(obs)

    def seed(self, seed: int) -> None:
        """Reseed the sampling stream, so that sampled play is reproducible."""
        if self._reseed is not None:
            self._reseed(int(seed))


def policy_std(model: Any) -> np.ndarray:
    """Per action dimension, the standard deviation of a Gaussian SB3 policy (its
    state-independent ``exp(log_std)``); an error for a policy without one."""
    log_std = getattr(getattr(model, "policy", None), "log_std", None)
    if log_std is None:
        raise InvalidParameterError("the model's policy has no Gaussian log_std")
    return log_std.detach().exp().cpu().numpy().astype(float).reshape(-1)


def _sb3_policy(model: Any) -> JudgedPolicy:
    import torch

    stochastic = hasattr(model.policy, "get_distribution")
    std = None
    if getattr(model.policy, "log_std", None) is not None:
        std = policy_std(model)

    def mode(obs: np.ndarray) -> Any:
        return model.predict(obs, deterministic=True)[0]

    def sample(obs: np.ndarray) -> Any:
        return model.predict(obs, deterministic=False)[0]

    def entropy(obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            tensor, _ = model.policy.obs_to_tensor(np.asarray(obs))
            return model.policy.get_distribution(tensor).entropy().cpu().numpy().reshape(-1)

    return JudgedPolicy(
        mode,
        sample if stochastic else None,
        kind=f"SB3 {type(model).__name__}",
        std=std,
        reseed=torch.manual_seed if stochastic else None,
        entropy=entropy if stochastic else None,
        batched=True,
    )


def _torch_policy(module: Any, space: spaces.Space) -> JudgedPolicy:
    import torch

    module.eval()

    def forward(obs: np.ndarray) -> Any:
        with torch.no_grad():
            x = torch.as_tensor(np.asarray(obs, dtype=np.float32)[None])
            return module(x)[0]

    if isinstance(space, spaces.Discrete):
        generator = torch.Generator().manual_seed(0)

        def mode(obs: np.ndarray) -> Any:
            return int(torch.argmax(forward(obs)).item())

        def sample(obs: np.ndarray) -> Any:
            probs = torch.softmax(forward(obs), dim=-1)
            return int(torch.multinomial(probs, 1, generator=generator).item())

        def entropy(obs: np.ndarray) -> np.ndarray:
            with torch.no_grad():
                logits = module(torch.as_tensor(np.asarray(obs, dtype=np.float32)))
                return torch.distributions.Categorical(logits=logits).entropy().numpy()

        return JudgedPolicy(
            mode,
            sample,
            kind="torch module (logits)",
            reseed=lambda s: generator.manual_seed(s),
            entropy=entropy,
        )

    def mean(obs: np.ndarray) -> Any:
        return forward(obs).cpu().numpy().astype(space.dtype).reshape(space.shape)

    return JudgedPolicy(mean, None, kind="torch module (means)")


def as_policy(policy: Any, action_space: spaces.Space) -> JudgedPolicy:
    """The judge's adapter for ``policy``:

    - an SB3 model (anything with ``predict`` and ``policy``): mode is
      ``predict(obs, deterministic=True)``; it samples ``predict(obs,
      deterministic=False)`` where its policy has a distribution (PPO, A2C), seeded
      through torch's global generator;
    - a ``torch.nn.Module`` mapping a batch of observations to action logits (Discrete:
      mode argmax, samples from the softmax) or to action means (Box: mode only);
    - any other callable ``obs -> action`` of one observation: deterministic.
    """
    if isinstance(policy, JudgedPolicy):
        return policy
    if not isinstance(action_space, (spaces.Discrete, spaces.Box)):
        raise IncompatibleSpaceError(
            f"the judge plays Discrete and Box action spaces, got {action_space}"
        )
    if _is_sb3(policy):
        model_space = getattr(policy, "action_space", None)
        if model_space is not None and model_space != action_space:
            raise IncompatibleSpaceError(
                f"the model acts in {model_space}, the env expects {action_space}"
            )
        return _sb3_policy(policy)
    if _is_torch_module(policy):
        return _torch_policy(policy, action_space)
    if hasattr(policy, "predict"):  # an SB3-like predictor without a policy object
        return JudgedPolicy(
            lambda obs: policy.predict(obs, deterministic=True)[0], None, kind="predict"
        )
    if callable(policy):
        return JudgedPolicy(policy, None, kind="callable")
    raise InvalidParameterError(
        f"cannot judge a {type(policy).__name__}: give an SB3 model, a torch.nn.Module "
        "or a callable obs -> action"
    )


class NoisyPolicy:
    """A policy's mode with noise of one ``level`` (SB3 ``predict`` signature).

    Discrete actions: each action is replaced by a uniformly random one with
    probability ``level``. Continuous actions: ``N(0, level²)`` (``level`` a number or
    one std per dimension) is added to each dimension and the result clipped to the
    action bounds. ``model`` is an SB3-like model (``predict``) or a
    :class:`JudgedPolicy` (its mode is used).
    """

    def __init__(self, model: Any, action_space: spaces.Space, level: Any, seed: int = 0):
        self.model = model
        self.action_space = action_space
        self.level = np.asarray(level, dtype=float) if np.ndim(level) else float(level)
        self.rng = np.random.default_rng(seed)

    def _base(self, obs: Any, deterministic: bool) -> Any:
        if isinstance(self.model, JudgedPolicy):
            return self.model.mode(obs)
        return self.model.predict(obs, deterministic=deterministic)[0]

    def predict(self, obs: Any, deterministic: bool = True) -> tuple[Any, None]:
        """The model's action (or batch of actions) with noise added."""
        action = np.array(self._base(obs, deterministic))
        if isinstance(self.action_space, spaces.Discrete):
            swap = self.rng.random(action.shape) < self.level
            random = self.rng.integers(0, int(self.action_space.n), action.shape)
            return np.where(swap, random, action), None
        noisy = action + self.rng.normal(0.0, self.level, action.shape)
        low, high = self.action_space.low, self.action_space.high
        return np.clip(noisy, low, high).astype(action.dtype), None


def match_level(
    entropy_at: Callable[[float], float],
    target: float,
    low: float,
    high: float,
    iterations: int = 8,
) -> float:
    """Bisection for the noise level whose mean action entropy equals ``target``.

    ``entropy_at`` must grow with the level. If even ``low`` is above the target the
    answer is ``low`` (noise cannot lower entropy); if ``high`` is below it, ``high``.
    """
    if entropy_at(low) >= target:
        return low
    if entropy_at(high) <= target:
        return high
    for _ in range(iterations):
        mid = (low + high) / 2
        if entropy_at(mid) < target:
            low = mid
        else:
            high = mid
    return (low + high) / 2


def mixing_entropy(level: float, n: int) -> float:
    """Entropy (nats) of a deterministic action replaced by a uniform one of ``n`` with
    probability ``level``: the mode keeps ``1 - level + level / n``."""
    if level <= 0:
        return 0.0
    keep, other = 1.0 - level + level / n, level / n
    return float(-keep * np.log(keep) - (n - 1) * other * np.log(other))


def mixing_level(entropy: float, n: int, iterations: int = 60) -> float:
    """The replacement probability whose :func:`mixing_entropy` is ``entropy``
    (bisection; 0 for no entropy, 1 at or above ``log n``)."""
    if n < 2 or entropy <= 0:
        return 0.0
    if entropy >= np.log(n):
        return 1.0
    low, high = 0.0, 1.0
    for _ in range(iterations):
        mid = (low + high) / 2
        if mixing_entropy(mid, n) < entropy:
            low = mid
        else:
            high = mid
    return (low + high) / 2
