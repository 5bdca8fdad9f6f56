"""LeanDQN: SB3's DQN with a leaner update step, for the grid world's fast path.

The same algorithm as :class:`stable_baselines3.DQN`, the same updates per transition and
the same random draws; only the work per update is smaller. For an MLP Q-network
(``Linear``/``ReLU`` layers on a flat ``Box`` observation), a uniform replay buffer and
SB3's default Adam, :meth:`LeanDQN.train`

- draws the replay indices of all ``gradient_steps`` in SB3's order (so the numpy
  random stream is SB3's) and gathers them in one indexing per buffer array;
- computes the target network's values for all steps in one forward pass. This is
  the same as SB3's per-step passes: DQN moves the target network in ``_on_step``
  (during collection), never inside ``train()``, whatever ``target_update_interval``;
- runs each gradient step as plain tensor operations: the forward pass, the Huber
  loss's gradient and the backward pass written out (SB3's autograd graph for this
  network computes the same products), ``clip_grad_norm_``'s arithmetic, and Adam's
  single-tensor update on one flat vector (the parameters and Adam's moments are views
  into flat buffers, so the policy's ``state_dict`` and the optimizer's state stay
  SB3's own and a saved model loads with ``DQN.load``).

Anything else (another network, optimizer or buffer, a ``VecNormalize``) falls back
to SB3's ``train()``. ``predict`` takes the same shortcut for a batch of observations.

``act_per_episode=True`` is a diagnostic, not SB3's algorithm: each env acts, for a whole
episode, with the Q-network as it was at that episode's first step, while the updates go
on as before. It isolates within-episode policy drift: with N envs stepped together an
episode sees N times the updates it sees with one env at the same updates per
transition (BENCHMARKS.md, "The grid world's training paths").
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import stable_baselines3
import torch as th
import torch.nn.functional as F
from gymnasium import spaces
from stable_baselines3 import DQN
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.torch_layers import FlattenExtractor
from torch import nn

from sadrl.errors import InvalidParameterError

__all__ = ["EPISODE_POLICY_FLAG", "SB3_VERIFIED", "LeanDQN", "lean_supported", "sb3_verified"]

#: The Stable-Baselines3 release line the lean update was verified against, bit for bit
#: (tests/training/test_fast_dqn.py). On any other, LeanDQN trains with SB3's own update.
SB3_VERIFIED = "2.9."


def sb3_verified(version: str = stable_baselines3.__version__) -> bool:
    """Whether ``version`` of Stable-Baselines3 is one the lean update was verified on."""
    return version.startswith(SB3_VERIFIED)


_SB3_OK = sb3_verified()
if not _SB3_OK:  # one line, at import: never a silent divergence
    warnings.warn(
        f"sadrl: LeanDQN was verified against stable-baselines3 {SB3_VERIFIED}x, not "
        f"{stable_baselines3.__version__}: DQN trains with SB3's own update",
        RuntimeWarning,
        stacklevel=2,
    )

#: ``algo_kwargs`` key of :class:`LeanDQN`'s ``act_per_episode`` option.
EPISODE_POLICY_FLAG = "act_per_episode"

_ADAM_DEFAULTS = {
    "amsgrad": False,
    "weight_decay": 0,
    "maximize": False,
    "capturable": False,
    "differentiable": False,
    "decoupled_weight_decay": False,
}


def _mlp_layers(q_net: nn.Module) -> list[nn.Linear] | None:
    """The Linear layers of an SB3 QNetwork that is Linear (ReLU Linear)* on a flat
    extractor, else None."""
    if type(getattr(q_net, "features_extractor", None)) is not FlattenExtractor:
        return None
    seq = getattr(q_net, "q_net", None)
    if not isinstance(seq, nn.Sequential) or len(seq) % 2 == 0:
        return None
    modules = list(seq)
    for i, module in enumerate(modules):
        if type(module) is not (nn.Linear if i % 2 == 0 else nn.ReLU):
            return None
    return [m for m in modules if isinstance(m, nn.Linear)]


def _uniform_buffer(model: DQN) -> bool:
    """Whether the replay buffer is one the lean update samples exactly as SB3 does."""
    buffer = model.replay_buffer
    return (
        type(buffer) is ReplayBuffer
        and not buffer.optimize_memory_usage
        and model._vec_normalize_env is None
    )


def lean_supported(model: DQN) -> bool:
    """Whether :class:`LeanDQN` takes its lean path for ``model`` (else SB3's): never on a
    Stable-Baselines3 it was not verified against."""
    if not _SB3_OK:
        return False
    policy = model.policy
    space = model.observation_space
    if not (isinstance(space, spaces.Box) and len(space.shape) == 1):
        return False
    if space.dtype != np.float32 or model.device.type != "cpu":
        return False
    if _mlp_layers(policy.q_net) is None or _mlp_layers(policy.q_net_target) is None:
        return False
    opt = policy.optimizer
    if type(opt) is not th.optim.Adam or len(opt.param_groups) != 1:
        return False
    group = opt.param_groups[0]
    if any(group.get(k, v) != v for k, v in _ADAM_DEFAULTS.items()):
        return False
    if group.get("fused") or group.get("foreach"):  # other arithmetic than single-tensor
        return False
    if any(isinstance(x, th.Tensor) for x in (group["lr"], group["eps"], *group["betas"])):
        return False
    return _uniform_buffer(model)


@dataclass
class _Flat:
    """The online network's parameters, gradients and Adam moments as flat buffers,
    with the per-tensor views that the modules and the optimizer hold."""

    params: list[nn.Parameter]
    data: th.Tensor
    grad: th.Tensor
    exp_avg: th.Tensor
    exp_avg_sq: th.Tensor
    grads: list[th.Tensor]
    moments: list[tuple[th.Tensor, th.Tensor, th.Tensor]]
    step: float

    @classmethod
    def build(cls, params: list[nn.Parameter], optimizer: th.optim.Optimizer) -> _Flat:
        """Move ``params`` and their Adam state into flat buffers (values unchanged)."""
        sizes = [p.numel() for p in params]
        with th.no_grad():
            data = th.cat([p.detach().reshape(-1) for p in params])
        grad = th.zeros_like(data)
        exp_avg, exp_avg_sq = th.zeros_like(data), th.zeros_like(data)
        steps = []
        offset = 0
        grads, moments = [], []
        for p, n in zip(params, sizes, strict=True):
            sl = slice(offset, offset + n)
            offset += n
            p.data = data[sl].view_as(p)
            grads.append(grad[sl].view_as(p))
            state = optimizer.state[p]
            m, v = exp_avg[sl].view_as(p), exp_avg_sq[sl].view_as(p)
            step = th.tensor(0.0, dtype=th.get_default_dtype())
            if state:
                m.copy_(state["exp_avg"])
                v.copy_(state["exp_avg_sq"])
                step.copy_(state["step"])
            state.update({"step": step, "exp_avg": m, "exp_avg_sq": v})
            steps.append(float(step))
            moments.append((step, m, v))
        if len(set(steps)) != 1:
            raise ValueError("the parameters' Adam steps differ")
        return cls(params, data, grad, exp_avg, exp_avg_sq, grads, moments, steps[0])

    def valid(self, optimizer: th.optim.Optimizer) -> bool:
        """Whether the modules and the optimizer still hold these buffers' views (a
        ``load_state_dict`` of the optimizer or a ``.to()`` replaces them)."""
        state = optimizer.state
        ptr = self.data.data_ptr()
        size = self.data.element_size()
        offset = 0
        for p, (step, m, v) in zip(self.params, self.moments, strict=True):
            if p.data_ptr() != ptr + offset * size:
                return False
            s = state.get(p)
            if not s or s["exp_avg"] is not m or s["exp_avg_sq"] is not v or s["step"] is not step:
                return False
            offset += p.numel()
        return True


def _forward(h: th.Tensor, layers: list[tuple[th.Tensor, th.Tensor]]) -> list[th.Tensor]:
    """Every layer's output (after its ReLU) of the MLP, input first."""
    outs = [h]
    last = len(layers) - 1
    for i, (w, b) in enumerate(layers):
        h = F.linear(h, w, b)
        if i < last:
            h = th.relu(h)
        outs.append(h)
    return outs


def _batched_forward(h: th.Tensor, layers: list[tuple[th.Tensor, th.Tensor]]) -> th.Tensor:
    """The MLP's output for row i of ``h`` under weights ``[i]`` of each stacked layer."""
    last = len(layers) - 1
    h = h.unsqueeze(2)
    for i, (w, b) in enumerate(layers):
        h = th.baddbmm(b.unsqueeze(2), w, h)
        if i < last:
            h = th.relu(h)
    return h.squeeze(2)


class LeanDQN(DQN):
    """:class:`~stable_baselines3.DQN` with the lean update step of this module; saves
    and loads as SB3's DQN (``DQN.load`` reads its files).

    ``act_per_episode``: during training each env acts with the Q-network as it was at
    its episode's first action (the module docstring); any other ``predict`` call
    (evaluation, sampled or greedy) uses the current one.
    """

    _flat: _Flat | None = None
    _lean: bool | None = None
    #: per env, the Q-network's layers at its episode's start (stacked), and which envs
    #: have begun a new episode since
    _episode_layers: list[tuple[th.Tensor, th.Tensor]] | None = None
    _episode_fresh: np.ndarray | None = None
    #: set while SB3's rollout picks the envs' actions: only then act per episode
    _in_rollout: bool = False

    def __init__(self, *args: Any, act_per_episode: bool = False, **kwargs: Any) -> None:
        if not isinstance(act_per_episode, bool):
            raise InvalidParameterError(
                f"{EPISODE_POLICY_FLAG} must be true or false, got {act_per_episode!r}"
            )
        self.act_per_episode = act_per_episode
        super().__init__(*args, **kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()
        if self.act_per_episode and not lean_supported(self):
            raise InvalidParameterError(
                f"{EPISODE_POLICY_FLAG} needs the lean path's MLP Q-network on flat Box "
                "observations (sadrl.training.fast_dqn.lean_supported)"
            )

    def _excluded_save_params(self) -> list[str]:
        return [
            *super()._excluded_save_params(),
            "_flat",
            "_lean",
            "_episode_layers",
            "_episode_fresh",
            "_in_rollout",
        ]

    def _sample_action(self, *args: Any, **kwargs: Any) -> tuple[np.ndarray, np.ndarray]:
        """SB3's; its ``predict`` call is the rollout's, which acts per episode."""
        self._in_rollout = True
        try:
            return super()._sample_action(*args, **kwargs)
        finally:
            self._in_rollout = False

    def _setup_learn(self, *args: Any, **kwargs: Any) -> Any:
        """SB3's setup; if it reset the env, every env starts an episode afresh."""
        before = self._last_obs
        result = super()._setup_learn(*args, **kwargs)
        if self._last_obs is not before:
            self._episode_fresh = None
        return result

    def _store_transition(
        self,
        replay_buffer: ReplayBuffer,
        buffer_action: np.ndarray,
        new_obs: Any,
        reward: np.ndarray,
        dones: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        """SB3's; notes which envs begin a new episode at their next action."""
        super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)
        if self.act_per_episode and self._episode_fresh is not None:
            self._episode_fresh |= np.asarray(dones, dtype=bool)

    def _episode_policy(self, n: int) -> list[tuple[th.Tensor, th.Tensor]]:
        """The stacked per-env layers, with the current network copied into the envs
        whose episode has just begun (all of them on the first call)."""
        layers = [(m.weight, m.bias) for m in _mlp_layers(self.q_net) or []]
        fresh = self._episode_fresh
        if self._episode_layers is None or fresh is None or fresh.shape != (n,):
            self._episode_layers = [
                (w.detach().expand(n, *w.shape).clone(), b.detach().expand(n, *b.shape).clone())
                for w, b in layers
            ]
        elif fresh.any():
            idx = th.from_numpy(np.flatnonzero(fresh))
            for (ws, bs), (w, b) in zip(self._episode_layers, layers, strict=True):
                ws[idx] = w.detach()
                bs[idx] = b.detach()
        self._episode_fresh = np.zeros(n, dtype=bool)
        return self._episode_layers

    def _lean_state(self) -> _Flat | None:
        """The flat buffers, (re)built when missing or stale; None off the lean path
        (checked again whenever the buffers go stale, e.g. a new optimizer)."""
        if self._lean is False:
            return None
        opt = self.policy.optimizer
        if self._flat is not None and self._flat.valid(opt):
            return self._flat
        self._flat = None
        layers = _mlp_layers(self.q_net)
        params = [t for layer in layers or [] for t in layer.parameters()]
        own = [id(p) for p in opt.param_groups[0]["params"]]
        self._lean = lean_supported(self) and [id(p) for p in params] == own
        if self._lean:
            self._flat = _Flat.build(params, opt)
        return self._flat

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        """SB3's ``DQN.train``, the same updates on the same samples, with less work."""
        flat = self._lean_state()
        if flat is None or gradient_steps < 1 or not _uniform_buffer(self):
            super().train(gradient_steps, batch_size)
            return
        # no set_training_mode(True): Linear/ReLU layers act the same in both modes
        opt = self.policy.optimizer
        self._update_learning_rate(opt)
        group = opt.param_groups[0]
        lr, (beta1, beta2), eps = group["lr"], group["betas"], group["eps"]
        buffer = self.replay_buffer
        assert isinstance(buffer, ReplayBuffer)
        upper = buffer.buffer_size if buffer.full else buffer.pos
        rows, envs = [], []
        for _ in range(gradient_steps):  # SB3's draws, in SB3's order
            rows.append(np.random.randint(0, upper, size=batch_size))
            envs.append(np.random.randint(0, high=buffer.n_envs, size=(batch_size,)))
        i, j = np.concatenate(rows), np.concatenate(envs)
        obs = th.from_numpy(buffer.observations[i, j, :])
        next_obs = th.from_numpy(buffer.next_observations[i, j, :])
        actions = th.from_numpy(buffer.actions[i, j, :]).long()
        dones = th.from_numpy((buffer.dones[i, j] * (1 - buffer.timeouts[i, j])).reshape(-1, 1))
        rewards = th.from_numpy(buffer.rewards[i, j].reshape(-1, 1))
        layers = [(m.weight, m.bias) for m in _mlp_layers(self.q_net) or []]
        grads = flat.grads
        losses = []
        with th.no_grad():
            target_layers = [(m.weight, m.bias) for m in _mlp_layers(self.q_net_target) or []]
            next_q = _forward(next_obs, target_layers)[-1].max(dim=1)[0].reshape(-1, 1)
            targets = rewards + (1 - dones) * self.gamma * next_q
            max_norm = float(self.max_grad_norm)
            scale = 1.0 / batch_size
            for k in range(gradient_steps):
                sl = slice(k * batch_size, (k + 1) * batch_size)
                outs = _forward(obs[sl], layers)
                act = actions[sl]
                q_taken = outs[-1].gather(1, act)
                target = targets[sl]
                losses.append(F.smooth_l1_loss(q_taken, target))
                # d(mean Huber)/dq, as smooth_l1_loss_backward computes it (beta = 1)
                delta = (q_taken - target).clamp_(-1.0, 1.0).mul_(scale)
                dout = th.zeros_like(outs[-1]).scatter_(1, act, delta)
                for n in range(len(layers) - 1, -1, -1):
                    th.mm(outs[n].t(), dout, out=grads[2 * n].t())
                    th.sum(dout, 0, out=grads[2 * n + 1])
                    if n:
                        dout = th.ops.aten.threshold_backward(dout.mm(layers[n][0]), outs[n], 0)
                # clip_grad_norm_(parameters, max_norm)
                total = th.linalg.vector_norm(th.stack(th._foreach_norm(grads, 2.0)), 2.0)
                clip = th.clamp(max_norm / (total + 1e-6), max=1.0)
                flat.grad.mul_(clip)
                # Adam (single-tensor form), on the flat vector
                flat.step += 1
                flat.exp_avg.lerp_(flat.grad, 1 - beta1)
                flat.exp_avg_sq.mul_(beta2).addcmul_(flat.grad, flat.grad, value=1 - beta2)
                bias1 = 1 - beta1**flat.step
                bias2_sqrt = (1 - beta2**flat.step) ** 0.5
                denom = (flat.exp_avg_sq.sqrt() / bias2_sqrt).add_(eps)
                flat.data.addcdiv_(flat.exp_avg, denom, value=-lr / bias1)
            for step, _, _ in flat.moments:
                step.fill_(flat.step)
        self._n_updates += gradient_steps
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/loss", np.mean(th.stack(losses).tolist()))

    def predict(
        self,
        observation: np.ndarray | dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """SB3's ε-greedy ``predict`` (the same draws); a batch of flat observations
        takes the network's greedy action without SB3's per-call conversions."""
        batch = (
            isinstance(observation, np.ndarray)
            and observation.ndim == 2
            and observation.shape[1:] == self.observation_space.shape
            and observation.dtype == np.float32
            and state is None
            and self._lean_state() is not None
        )
        per_episode = self.act_per_episode and self._in_rollout and not deterministic
        if not batch:
            if per_episode:
                raise InvalidParameterError(
                    f"{EPISODE_POLICY_FLAG} acts on a batch of flat float32 observations "
                    "(one row per env); got another form, so it cannot keep each "
                    "episode's network"
                )
            return super().predict(observation, state, episode_start, deterministic)
        assert isinstance(observation, np.ndarray)
        n = observation.shape[0]
        with th.no_grad():
            episode_layers = self._episode_policy(n) if per_episode else None
            if not deterministic and np.random.rand() < self.exploration_rate:
                return np.array([self.action_space.sample() for _ in range(n)]), state
            obs = th.as_tensor(observation)
            if episode_layers is not None:
                q = _batched_forward(obs, episode_layers)
            else:
                q = _forward(obs, [(m.weight, m.bias) for m in _mlp_layers(self.q_net) or []])[-1]
        return q.argmax(dim=1).numpy(), state
