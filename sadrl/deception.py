"""The SAD-RL scorer as pure functions: the split, equation 2's accuracy, the config;
the rewards it pays live in :mod:`sadrl.rewards` (re-exported here).

Nothing here knows about Gymnasium or Stable-Baselines3. The single-env wrapper and
the VecEnv wrapper both call :func:`score_episode`, so there is one implementation of
Algorithm 1, lines 13-20.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sadrl.errors import HorizonError, InvalidParameterError
from sadrl.rewards import (
    REWARD_KINDS,
    TASK_REWARDS,
    RewardKind,
    additive_reward,
    paper_reward,
    task_timed_reward,
    terminal_reward,
)
from sadrl.surrogates.presets import Surrogate, fit_predict

__all__ = [
    "DECEPTION_OPTIONS",
    "DEGENERATE_ACCURACY",
    "OBJECTIVES",
    "REWARD_KINDS",
    "SCORE_ON",
    "TASK_REWARDS",
    "DeceptionConfig",
    "EpisodeScore",
    "action_entropy",
    "adapt_lam",
    "additive_reward",
    "check_cross_episode",
    "check_lam",
    "check_objective",
    "check_scorable",
    "deception_config",
    "paper_reward",
    "resolve_horizon",
    "score_episode",
    "split_indices",
    "surrogate_accuracy",
    "task_timed_reward",
    "terminal_reward",
]


#: What the agent is paid for being hard to read (:mod:`sadrl.objectives`): ``sad`` the
#: surrogate's terminal reward (λ), ``ambiguity`` and ``exaggeration`` a per-step reward
#: from a goal recogniser's posterior (β), ``info-reg`` a policy-loss term (β, PPO only).
OBJECTIVES: tuple[str, ...] = ("sad", "ambiguity", "exaggeration", "info-reg")
#: The actions the per-episode surrogate is fitted and scored on: those ``taken`` or the
#: policy's ``mode`` at every visited state (sampling noise then earns nothing).
SCORE_ON: tuple[str, ...] = ("taken", "mode")

#: A of an episode too short to split: 0.5 makes the paper's deception term (1 - 2A) zero.
DEGENERATE_ACCURACY = 0.5


def split_indices(
    n: int, val_fraction: float, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Split ``range(n)`` into disjoint random train and validation index sets.

    The validation set holds ``round(val_fraction * n)`` indices, clamped so that both
    sets have at least one element. Needs ``n >= 2``.
    """
    perm, n_val = _split_permutation(n, val_fraction, rng)
    return np.sort(perm[n_val:]), np.sort(perm[:n_val])


def _split_permutation(
    n: int, val_fraction: float, rng: np.random.Generator
) -> tuple[np.ndarray, int]:
    """:func:`split_indices`'s draw: a permutation of ``range(n)`` whose first ``n_val``
    entries are the validation indices."""
    if n < 2:
        raise InvalidParameterError(f"cannot split {n} samples into two non-empty sets")
    n_val = min(max(round(val_fraction * n), 1), n - 1)
    return rng.permutation(n), n_val


def surrogate_accuracy(
    predicted: np.ndarray, actual: np.ndarray, *, discrete: bool, epsilon: float = 0.5
) -> float:
    """Equation 2: the fraction of predictions that match the true action.

    Discrete actions count exact equality; continuous ones count
    ``max_i |predicted_i - actual_i| <= epsilon`` (the infinity norm, boundary included).
    """
    predicted = np.asarray(predicted)
    actual = np.asarray(actual)
    if len(actual) == 0:
        raise InvalidParameterError("accuracy of an empty validation set is undefined")
    if discrete:
        hits = predicted.reshape(len(actual)) == actual.reshape(len(actual))
    else:
        diff = np.abs(predicted.reshape(len(actual), -1) - actual.reshape(len(actual), -1))
        hits = diff.max(axis=1) <= epsilon
    return np.count_nonzero(hits) / len(actual)


#: Up to this many joint bins, :func:`action_entropy` counts with ``np.bincount``.
_BINCOUNT_CELLS = 1 << 16


def action_entropy(
    actions: np.ndarray,
    *,
    n_actions: int | None = None,
    low: np.ndarray | None = None,
    high: np.ndarray | None = None,
    bins: int = 10,
) -> float:
    """Empirical entropy (nats) of an episode's actions.

    Discrete actions (``n_actions`` given) use their counts. Continuous actions are
    binned into ``bins`` equal-width bins per dimension over ``[low, high]`` (values
    outside are put in the end bins) and the entropy is that of the joint bin counts.

    An infinite bound (``Box(-inf, inf)``) is replaced by the episode's own extreme on
    that side: bins over a width of infinity would put every action in one bin (an
    entropy of 0 for any policy). An estimator rather than an error, so that an env
    with unbounded actions still trains; such a dimension's entropy measures the spread
    of the episode's actions relative to their own range (constant actions: 0), not on
    a scale shared by episodes.
    """
    actions = np.asarray(actions)
    if len(actions) == 0:
        return 0.0
    if n_actions is not None:
        counts = np.bincount(actions.astype(np.int64).reshape(-1), minlength=n_actions)
    else:
        if low is None or high is None:
            raise InvalidParameterError("continuous action entropy needs low and high bounds")
        flat = np.asarray(actions.reshape(len(actions), -1), dtype=np.float64)
        dims = flat.shape[1]
        lo = np.asarray(low, dtype=np.float64).reshape(-1)
        hi = np.asarray(high, dtype=np.float64).reshape(-1)
        if lo.shape != (dims,) or hi.shape != (dims,):
            lo, hi = np.broadcast_to(lo, (dims,)), np.broadcast_to(hi, (dims,))
        lo = np.where(np.isfinite(lo), lo, flat.min(axis=0))
        hi = np.where(np.isfinite(hi), hi, flat.max(axis=0))
        # counts of the joint cells in lexicographic order (cells[:, 0] most significant)
        counts = _joint_counts(flat, lo, hi, bins)
    p = counts[counts > 0] / counts.sum()
    return float(-(p * np.log(p)).sum()) + 0.0  # + 0.0: one bin's -0.0 reads as 0.0


def _joint_counts(flat: np.ndarray, lo: np.ndarray, hi: np.ndarray, bins: int) -> np.ndarray:
    """The counts of the joint bins of ``flat``'s rows with numpy, in lexicographic order
    (column 0 most significant): every bin up to the last one used, or past 2**16 bins
    the used ones only."""
    cells = ((flat - lo) / np.where(hi > lo, hi - lo, 1.0) * bins).astype(np.int64)
    np.minimum(np.maximum(cells, 0, out=cells), bins - 1, out=cells)
    dims = flat.shape[1]
    if bins**dims > _BINCOUNT_CELLS:
        return np.unique(cells, axis=0, return_counts=True)[1]
    if dims <= 3:  # Horner's rule: cheaper than a matrix product for few columns
        codes = cells[:, 0]
        for k in range(1, dims):
            codes = codes * bins + cells[:, k]
    else:
        codes = cells @ bins ** np.arange(dims - 1, -1, -1)
    return np.bincount(codes)


def adapt_lam(lam: float, accuracy: float, target: float, lr: float, lam_max: float) -> float:
    """One step of λ as a Lagrange multiplier: ``clip(λ + lr·(A − target), 0, lam_max)``.

    λ rises while the surrogate predicts the agent better than the target accuracy and
    falls (to 0) while it predicts it worse, so the agent is pushed exactly as hard as
    needed to hold its accuracy at the target.
    """
    return float(min(max(lam + lr * (accuracy - target), 0.0), lam_max))


def check_cross_episode(config: Any) -> None:
    """Check the memory-surrogate and adaptive-λ settings of ``config`` (a
    :class:`DeceptionConfig` or a ``TrainConfig``: ``memory``, ``memory_pairs``,
    ``target_accuracy``, ``lam_lr``, ``lam_max``, ``lam``, ``reward``); named errors."""
    for name, minimum in (("memory", 0), ("memory_pairs", 1)):
        value = getattr(config, name)
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
            raise InvalidParameterError(f"{name} must be an int >= {minimum}, got {value!r}")
    a = config.target_accuracy
    if a is None:
        return
    if isinstance(a, bool) or not isinstance(a, (int, float)) or not 0.0 <= a <= 1.0:
        raise InvalidParameterError(f"target_accuracy must lie in [0, 1], got {a!r}")
    lr = config.lam_lr
    if isinstance(lr, bool) or not isinstance(lr, (int, float)) or not lr > 0:
        raise InvalidParameterError(f"lam_lr must be a number > 0, got {lr!r}")
    check_lam(config.lam_max, config.reward)
    if config.lam > config.lam_max:
        raise InvalidParameterError(
            f"lam ({config.lam}) must not exceed lam_max ({config.lam_max})"
        )


def check_objective(config: Any) -> None:
    """Check ``objective``, ``score_on`` and ``beta`` of ``config``; named errors."""
    if config.objective not in OBJECTIVES:
        raise InvalidParameterError(
            f"objective must be one of {', '.join(OBJECTIVES)}, got {config.objective!r}"
        )
    if config.score_on not in SCORE_ON:
        raise InvalidParameterError(
            f"score_on must be one of {', '.join(SCORE_ON)}, got {config.score_on!r}"
        )
    b = config.beta
    if isinstance(b, bool) or not isinstance(b, (int, float)) or not math.isfinite(b) or b < 0:
        raise InvalidParameterError(f"beta must be a finite number >= 0, got {b!r}")


def resolve_horizon(
    explicit: int | None, limits: Sequence[int | None], *, reward: str
) -> int | None:
    """The horizon H of a run: ``explicit`` if given, else the smallest of ``limits``
    (every step limit that can end an episode: the registered ``TimeLimit``, the env's
    own ``max_episode_steps``).

    An explicit H below one of the limits is an :class:`HorizonError` for every reward:
    episodes could run past H, and ``H - T < 0`` would flip the sign of the task rewards;
    ``additive`` does not use H, but a run would record it beside longer episodes.
    """
    known = [int(x) for x in limits if x is not None]
    natural = min(known) if known else None
    if explicit is None:
        return natural
    if natural is not None and explicit < natural:
        why = (
            f"flip the sign of reward={reward!r}"
            if reward in TASK_REWARDS
            else f"be recorded beside a horizon they exceed (reward={reward!r} does not use H)"
        )
        raise HorizonError(
            f"horizon {explicit} is shorter than the env's step limit {natural}: episodes "
            f"could run past H and {why}; use a horizon of at least {natural} (or leave it "
            "to the env)"
        )
    return int(explicit)


def check_lam(lam: Any, reward: str) -> None:
    """Raise :class:`InvalidParameterError` unless ``lam`` is valid for ``reward``:
    in [0, 1] for the task rewards (``paper``, ``task-timed``), >= 0 for ``additive``."""
    if isinstance(lam, bool) or not isinstance(lam, (int, float)) or not math.isfinite(lam):
        raise InvalidParameterError(f"lam must be a finite number, got {lam!r}")
    if reward in TASK_REWARDS and not 0.0 <= lam <= 1.0:
        raise InvalidParameterError(f"lam must be in [0, 1] for reward={reward!r}, got {lam}")
    if reward == "additive" and lam < 0.0:
        raise InvalidParameterError(f"lam must be >= 0 for reward='additive', got {lam}")


def _help(text: str) -> dict[str, str]:
    """A field's help text (its CLI flag's help)."""
    return {"help": text}


@dataclass(frozen=True)
class DeceptionConfig:
    """Everything that fixes how an episode is scored: the one object that carries the
    SAD-RL options. Every wrapper form takes one (or its fields as keywords), and
    ``TrainConfig.deception`` builds one from a run's settings.

    ``lam``: deception weight λ, in [0, 1] for ``"paper"`` and ``"task-timed"``, >= 0
    for ``"additive"``. ``reward``: ``"paper"`` (equation 1), ``"task-timed"`` or
    ``"additive"``. ``epsilon``: equation 2's tolerance for continuous actions.
    ``val_fraction``: the share of an episode's pairs held out. ``horizon``: H (None: a
    wrapper takes the env's step limit). ``surrogate``: a preset name, any
    scikit-learn-style estimator (cloned fresh for every fit), or None for the default
    of the action space. ``discrete``: set by the wrapper from the action space.
    ``memory``, ``memory_pairs``: the surrogate with memory (see the README).
    ``target_accuracy``, ``lam_lr``, ``lam_max``: adaptive λ. ``objective``, ``score_on``,
    ``beta``: what else the agent is paid for (:mod:`sadrl.objectives`). A config without a
    horizon is a spec: a wrapper resolves H before it scores (:func:`check_scorable`).
    """

    lam: float = field(metadata=_help("deception weight lambda"))
    reward: RewardKind = field(
        default="paper", metadata=_help("terminal reward: paper, task-timed or additive")
    )
    epsilon: float = field(default=0.5, metadata=_help("equation-2 tolerance, continuous"))
    val_fraction: float = field(default=0.3, metadata=_help("held-out share of each episode"))
    horizon: int | None = field(default=None, metadata=_help("H (default: the env's limit)"))
    discrete: bool = True
    #: fit on the pairs of the previous ``memory`` episodes too (0: the paper's split)
    memory: int = field(
        default=0, metadata=_help("fit the surrogate on the previous K episodes' pairs too")
    )
    #: at most this many remembered pairs in a fit (a seeded uniform subset beyond it)
    memory_pairs: int = field(
        default=10_000, metadata=_help("at most this many remembered pairs per fit")
    )
    #: adaptive λ: the running accuracy λ holds the agent at (None: λ stays fixed)
    target_accuracy: float | None = field(
        default=None, metadata=_help("adaptive lambda: the accuracy it holds the agent at")
    )
    lam_lr: float = field(default=0.05, metadata=_help("adaptive lambda's step size"))
    lam_max: float = field(default=1.0, metadata=_help("adaptive lambda's upper bound"))
    surrogate: Any = field(
        default=None, metadata=_help("surrogate preset (default: by action space)")
    )
    objective: str = field(
        default="sad",
        metadata=_help("deception objective: sad, ambiguity, exaggeration or info-reg"),
    )
    score_on: str = field(
        default="taken",
        metadata=_help("fit and score the surrogate on the taken actions or the policy's mode"),
    )
    beta: float = field(
        default=1.0, metadata=_help("weight of the ambiguity, exaggeration or info-reg term")
    )

    def __post_init__(self) -> None:
        if self.reward not in REWARD_KINDS:
            raise InvalidParameterError(
                f"reward must be one of {', '.join(REWARD_KINDS)}, got {self.reward!r}"
            )
        check_lam(self.lam, self.reward)
        for name in ("epsilon", "val_fraction"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InvalidParameterError(f"{name} must be a number, got {value!r}")
        if not (math.isfinite(self.epsilon) and self.epsilon >= 0.0):
            raise InvalidParameterError(f"epsilon must be >= 0, got {self.epsilon}")
        if not 0.0 < self.val_fraction < 1.0:
            raise InvalidParameterError(f"val_fraction must be in (0, 1), got {self.val_fraction}")
        h = self.horizon
        if h is not None:
            if isinstance(h, bool) or not isinstance(h, (int, np.integer)) or h < 1:
                raise InvalidParameterError(f"horizon must be a positive integer, got {h!r}")
            object.__setattr__(self, "horizon", int(h))
        check_cross_episode(self)
        check_objective(self)


#: The options a user sets (every :class:`DeceptionConfig` field but ``discrete``, which
#: follows the action space): what the wrappers take as keywords.
DECEPTION_OPTIONS: tuple[str, ...] = tuple(
    f.name for f in dataclasses.fields(DeceptionConfig) if f.name != "discrete"
)


def deception_config(config: DeceptionConfig | None = None, **options: Any) -> DeceptionConfig:
    """``config`` with ``options`` replaced, or a new config from ``options`` (``lam``
    is then required); unknown options are an :class:`InvalidParameterError`."""
    unknown = set(options) - set(DECEPTION_OPTIONS)
    if unknown:
        raise InvalidParameterError(
            f"unknown deception options {sorted(unknown)}; choose from {DECEPTION_OPTIONS}"
        )
    if config is None:
        if "lam" not in options:
            raise InvalidParameterError("lam is required (or pass a DeceptionConfig)")
        return DeceptionConfig(**options)
    if not isinstance(config, DeceptionConfig):
        raise InvalidParameterError(
            f"config must be a DeceptionConfig (or λ as a number), got {type(config).__name__}"
        )
    return dataclasses.replace(config, **options) if options else config


def check_scorable(config: DeceptionConfig) -> None:
    """Raise :class:`InvalidParameterError` unless ``config`` can score an episode: the
    task rewards need the horizon H."""
    if config.reward in TASK_REWARDS and config.horizon is None:
        raise InvalidParameterError(
            f"reward={config.reward!r} needs the horizon H: pass horizon= or use an env "
            "with a step limit (its max_episode_steps, or gym.make(..., max_episode_steps=))"
        )


@dataclass(frozen=True)
class EpisodeScore:
    """The outcome of scoring one finished episode (what goes into ``info["sadrl"]``)."""

    surrogate_accuracy: float
    deception: float
    task_outcome: float
    terminal_reward: float
    env_reward: float
    episode_length: int
    horizon: int | None
    lam: float
    action_entropy: float
    n_train: int
    n_val: int
    degenerate: bool
    memory_pairs: int = 0

    def as_info(self) -> dict[str, Any]:
        """A plain dict for ``info["sadrl"]``."""
        return dict(self.__dict__)


def score_episode(
    observations: np.ndarray,
    actions: np.ndarray,
    *,
    config: DeceptionConfig,
    surrogate: Surrogate,
    rng: np.random.Generator,
    task_outcome: float,
    final_reward: float,
    entropy: float,
    lam: float | None = None,
    memory: tuple[np.ndarray, np.ndarray] | None = None,
) -> EpisodeScore:
    """Algorithm 1, lines 13-20: split, fit a fresh surrogate, score it, new terminal reward.

    ``observations[t]`` is the observation action ``actions[t]`` was chosen from.
    ``final_reward`` is the env's reward on the last step (kept in ``env_reward``).
    The surrogate's ``random_state`` is drawn from ``rng`` so results are seeded.
    ``lam`` is the λ in use (default ``config.lam``; adaptive λ moves it); ``memory``,
    (observations, actions) of earlier episodes, is added to the training split, so A
    says how predictable this episode is to a model that has watched those too
    (``memory_pairs`` in the score counts every pair the fit saw).
    """
    lam = config.lam if lam is None else float(lam)
    length = len(actions)
    if config.reward in TASK_REWARDS and config.horizon is not None and length > config.horizon:
        raise HorizonError(
            f"an episode of {length} steps is longer than the horizon H = {config.horizon}: "
            "equation 1's (H - T) would flip its sign"
        )
    if length < 2:
        accuracy, n_train, n_val, degenerate = DEGENERATE_ACCURACY, length, 0, True
    else:
        perm, n_val = _split_permutation(length, config.val_fraction, rng)
        seed = int(rng.integers(2**31 - 1))
        train, val = np.sort(perm[n_val:]), np.sort(perm[:n_val])
        x, y = observations[train], actions[train]
        if memory is not None and len(memory[1]) > 0:
            x = np.concatenate([memory[0], x])
            y = np.concatenate([memory[1], y])
        predicted = fit_predict(surrogate, x, y, observations[val], seed=seed)
        accuracy = surrogate_accuracy(
            predicted, actions[val], discrete=config.discrete, epsilon=config.epsilon
        )
        n_train, degenerate = length - n_val, False
    seen = n_train + (0 if memory is None or degenerate else len(memory[1]))
    terminal = terminal_reward(
        config.reward,
        task_outcome=task_outcome,
        final_reward=final_reward,
        accuracy=accuracy,
        lam=lam,
        horizon=config.horizon,
        length=length,
    )
    return EpisodeScore(
        surrogate_accuracy=accuracy,
        deception=1.0 - accuracy,
        task_outcome=float(task_outcome),
        terminal_reward=float(terminal),
        env_reward=float(final_reward),
        episode_length=length,
        horizon=config.horizon,
        lam=lam,
        action_entropy=entropy,
        n_train=n_train,
        n_val=n_val,
        degenerate=degenerate,
        memory_pairs=seen,
    )
