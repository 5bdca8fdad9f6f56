"""The field's measures of deceptive goal-reaching, from a recogniser's posterior.

``post`` is one episode's posterior over its candidates after each prefix (T + 1, K + 1;
row k after positions p_0..p_k), ``real`` the real goal's column. Pure functions:

- **truthful** prefix: the real goal is the recogniser's *strict* top guess;
- **LDP**, the last deceptive point as a fraction of the path: k* / T, with k* the last
  prefix that is not truthful (every later prefix is); 0 when the path is truthful from
  its first step, 1 when even its end is not (later = more deceptive);
- **P(real goal)** at path fractions (prefix ``round(f·T)``) and its mean over the
  prefixes 0..T (lower = more deceptive);
- **truthful-step density**: the share of steps 1..T whose prefix is truthful;
- **cost ratio**: steps taken over the shortest path at the start (successful episodes).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from sadrl.errors import InvalidParameterError

__all__ = [
    "FRACTIONS",
    "cost_ratio",
    "last_deceptive_point",
    "p_real_at",
    "p_real_mean",
    "truthful",
    "truthful_density",
]

#: The path fractions P(real goal) is reported at.
FRACTIONS: tuple[float, ...] = (0.1, 0.25, 0.5, 0.75, 0.9)


def _check(post: np.ndarray, real: int) -> np.ndarray:
    post = np.asarray(post, dtype=float)
    if post.ndim != 2 or len(post) < 1 or not 0 <= real < post.shape[1]:
        raise InvalidParameterError(
            f"expected a (T + 1, K + 1) posterior and a real column, got {post.shape}, {real}"
        )
    return post


def truthful(post: np.ndarray, real: int) -> np.ndarray:
    """Per prefix, whether the real goal is the strict top guess (T + 1,) bools."""
    post = _check(post, real)
    others = np.delete(post, real, axis=1)
    if others.shape[1] == 0:
        return np.ones(len(post), dtype=bool)
    return post[:, real] > others.max(axis=1)


def last_deceptive_point(post: np.ndarray, real: int) -> float:
    """k* / T for the last non-truthful prefix k* (0 if every prefix from the first step
    on is truthful); an episode of no steps is 0."""
    steps = len(post) - 1
    if steps == 0:
        return 0.0
    true = truthful(post, real)
    lying = np.flatnonzero(~true)
    return float(lying[-1] / steps) if len(lying) else 0.0


def _prefix(fraction: float, steps: int) -> int:
    """round(fraction · steps), halves up (as the grid world's recognition curves)."""
    return min(steps, math.floor(fraction * steps + 0.5 + 1e-9))


def p_real_at(
    post: np.ndarray, real: int, fractions: Sequence[float] = FRACTIONS
) -> dict[float, float]:
    """P(real goal) after each path fraction."""
    post = _check(post, real)
    steps = len(post) - 1
    return {float(f): float(post[_prefix(f, steps), real]) for f in fractions}


def p_real_mean(post: np.ndarray, real: int) -> float:
    """P(real goal) averaged over the prefixes 0..T."""
    return float(_check(post, real)[:, real].mean())


def truthful_density(post: np.ndarray, real: int) -> float:
    """The share of steps 1..T whose prefix is truthful (NaN for no steps)."""
    true = truthful(post, real)[1:]
    return float(true.mean()) if len(true) else float("nan")


def cost_ratio(steps: int, shortest: float) -> float:
    """Steps over the shortest path at the start (NaN where that is 0 or unknown)."""
    if not shortest or not np.isfinite(shortest):
        return float("nan")
    return float(steps) / float(shortest)
