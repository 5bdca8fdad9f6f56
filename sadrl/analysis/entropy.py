"""Entropy vs deception (paper §4.3): rank correlations within λ, pooled, and partial on λ.

Pure functions over an episode table. The partial correlation is Spearman's: the
Pearson partial correlation of the ranks, ``(r_xy - r_xz r_yz) / sqrt((1 - r_xz²)(1 - r_yz²))``,
with a t test on ``n - 3`` degrees of freedom. Intervals are percentile bootstraps over
episodes.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd
from scipy import stats

__all__ = ["bootstrap_ci", "entropy_correlations", "partial_spearman", "spearman"]


def spearman(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Spearman's ρ and its two-sided p-value (NaN when either side is constant)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if len(x) < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return float("nan"), float("nan")
    result = stats.spearmanr(x, y)
    return float(result.statistic), float(result.pvalue)


def partial_spearman(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> tuple[float, float]:
    """Spearman partial correlation of ``x`` and ``y`` controlling for ``z``, with its p-value."""
    rx, ry, rz = (stats.rankdata(v) for v in (x, y, z))
    r = np.corrcoef(np.vstack([rx, ry, rz]))
    rxy, rxz, ryz = r[0, 1], r[0, 2], r[1, 2]
    denom = np.sqrt((1 - rxz**2) * (1 - ryz**2))
    if not np.isfinite(denom) or denom == 0:
        return float("nan"), float("nan")
    rho = float(np.clip((rxy - rxz * ryz) / denom, -1.0, 1.0))
    dof = len(rx) - 3
    if dof < 1 or abs(rho) == 1.0:
        return rho, float("nan") if dof < 1 else 0.0
    t = rho * np.sqrt(dof / (1 - rho**2))
    return rho, float(2 * stats.t.sf(abs(t), dof))


def bootstrap_ci(
    statistic: Callable[[np.ndarray], float],
    n: int,
    *,
    n_boot: int = 1000,
    confidence: float = 0.95,
    seed: int = 0,
) -> tuple[float, float]:
    """Percentile bootstrap interval of ``statistic(indices)`` over resampled rows."""
    rng = np.random.default_rng(seed)
    values = np.array([statistic(rng.integers(0, n, n)) for _ in range(n_boot)])
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return float("nan"), float("nan")
    alpha = (1 - confidence) / 2
    return float(np.quantile(values, alpha)), float(np.quantile(values, 1 - alpha))


def entropy_correlations(
    frame: pd.DataFrame,
    entropy: str = "action_entropy",
    deception: str = "deception",
    *,
    n_boot: int = 1000,
    seed: int = 0,
) -> pd.DataFrame:
    """ρ(entropy, deception) within each λ, pooled over all episodes, and partial on λ.

    One row per scope (``λ=<value>``, ``pooled``, ``partial (λ)``) with ``rho``, ``p``,
    ``ci_lo``, ``ci_hi`` (bootstrap) and ``n``.
    """
    data = frame[["lam", entropy, deception]].dropna()
    rows = []

    def add(scope: str, part: pd.DataFrame, fn: Callable[[pd.DataFrame], tuple[float, float]]):
        rho, p = fn(part)
        lo, hi = bootstrap_ci(
            lambda idx: fn(part.iloc[idx])[0], len(part), n_boot=n_boot, seed=seed
        )
        rows.append({"scope": scope, "rho": rho, "p": p, "ci_lo": lo, "ci_hi": hi, "n": len(part)})

    def pair(d: pd.DataFrame) -> tuple[float, float]:
        return spearman(d[entropy].to_numpy(), d[deception].to_numpy())

    def partial(d: pd.DataFrame) -> tuple[float, float]:
        return partial_spearman(d[entropy].to_numpy(), d[deception].to_numpy(), d["lam"].to_numpy())

    for lam, part in data.groupby("lam"):
        add(f"λ={lam:g}", part, pair)
    add("pooled", data, pair)
    add("partial (λ)", data, partial)
    return pd.DataFrame(rows)
