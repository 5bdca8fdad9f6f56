"""Entropy vs deception (paper §4.3): does action entropy explain deception?

Pure functions over an episode table (``run_id``, ``lam``, ``seed``, optionally
``checkpoint``, an entropy and a deception column). A *model* is one (run, checkpoint);
all λ runs of one seed share evaluation episodes (and in Sharks and Minnows a base
policy), so the *seed* is the unit of replication. Episodes of one model are not
independent of another model's, and models differ in both entropy and deception, so a
correlation over pooled episodes mixes between-model drift into the within-model
question. The statistics of ``entropy_correlations``:

* per λ (primary): the mean over that λ's models of the within-model Spearman ρ (each
  model's own episodes), with a Student-t interval and a t test across seeds of the
  per-seed mean, a TOST equivalence p that it lies within a margin of 0, and beside
  them a bootstrap interval that resamples seeds (``boot_lo``, ``boot_hi``; with five
  seeds a percentile cluster bootstrap covers only about 83 % for a nominal 95 %, so
  the verdicts use the t interval);
* stratified (primary, "controlling for λ"): the mean over λ of those per-λ means,
  tested and bootstrapped across seeds the same way; it makes no assumption about how λ
  acts;
* pooled (description): Spearman ρ over all episodes, with a bootstrap over episodes;
  between-model differences count in it, so it describes the data and tests nothing;
* partial on λ (beside): the Spearman partial correlation, the Pearson partial
  correlation of the ranks ``(r_xy - r_xz r_yz) / sqrt((1 - r_xz²)(1 - r_yz²))`` with a t
  test on ``n - 3`` degrees of freedom over episodes; it removes only a monotone-linear λ
  effect on the ranks, not drift between models of one λ; its interval resamples seeds.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd
from scipy import stats

from sadrl.analysis.stats import cluster_bootstrap_ci, mean_ci, tost_p, untested_reason

__all__ = [
    "bootstrap_ci",
    "entropy_correlations",
    "partial_spearman",
    "spearman",
    "within_model_correlations",
]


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


def _model_keys(frame: pd.DataFrame) -> list[str]:
    """The columns that name a model: ``run_id`` and ``checkpoint`` when it says anything."""
    if "checkpoint" in frame.columns and frame["checkpoint"].notna().any():
        return ["run_id", "checkpoint"]
    return ["run_id"]


def within_model_correlations(
    frame: pd.DataFrame, entropy: str = "action_entropy", deception: str = "deception"
) -> pd.DataFrame:
    """Spearman ρ(entropy, deception) over each model's own episodes, one row per model.

    A model is a (``run_id``, ``checkpoint``) pair, or a run when there is no checkpoint
    column (or it is all NaN). Columns: ``run_id``, ``checkpoint`` (NaN without one),
    ``lam``, ``seed``, ``rho``, ``p`` and ``n`` (episodes with both values); ρ and p are
    NaN when either side is constant or there are fewer than 3 episodes.
    """
    columns = ["run_id", "checkpoint", "lam", "seed", "rho", "p", "n"]
    keys = _model_keys(frame)
    data = frame.dropna(subset=[entropy, deception])
    rows = []
    for key, part in data.groupby(keys, sort=True, dropna=False):
        key = key if isinstance(key, tuple) else (key,)
        rho, p = spearman(part[entropy].to_numpy(), part[deception].to_numpy())
        rows.append(
            {
                "run_id": key[0],
                "checkpoint": key[1] if len(key) > 1 else np.nan,
                "lam": part["lam"].iloc[0],
                "seed": part["seed"].iloc[0],
                "rho": rho,
                "p": p,
                "n": len(part),
            }
        )
    return pd.DataFrame(rows, columns=columns)


def _t_p(values: np.ndarray) -> float:
    """Two-sided one-sample t-test p for mean != 0; NaN where :func:`untested_reason`
    says a test across these seeds cannot say anything (too few seeds, no variance)."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if untested_reason(x):
        return float("nan")
    return float(stats.ttest_1samp(x, 0.0).pvalue)


def _mean_rho(models: pd.DataFrame) -> float:
    """The mean within-model ρ of ``models`` (NaN when none is defined)."""
    rho = models["rho"].to_numpy(dtype=float)
    rho = rho[np.isfinite(rho)]
    return float(rho.mean()) if len(rho) else float("nan")


def _stratified_rho(models: pd.DataFrame) -> float:
    """The mean over λ of the mean within-model ρ of each λ's models."""
    per_lam = models.groupby("lam")["rho"].mean()  # skips NaN
    return float(per_lam.mean()) if per_lam.notna().any() else float("nan")


def entropy_correlations(
    frame: pd.DataFrame,
    entropy: str = "action_entropy",
    deception: str = "deception",
    *,
    n_boot: int = 1000,
    seed: int = 0,
    margin: float = 0.1,
) -> pd.DataFrame:
    """ρ(entropy, deception) within models per λ and stratified on λ; pooled and partial beside.

    One row per scope (``λ=<value>`` for each λ, ``stratified``, ``pooled``,
    ``partial (λ)``; see the module docstring) with columns ``scope``, ``statistic``
    (its name), ``rho``, ``ci_lo``, ``ci_hi`` (95 %), ``ci_method``,
    ``boot_lo``, ``boot_hi`` (seed cluster bootstrap; for the pooled row the episode
    bootstrap), ``p``, ``p_tost`` (equivalence within ±``margin``; primary rows only), ``n``
    (episodes), ``n_models`` and ``n_seeds`` (those the statistic uses: for the primary
    rows, models with a defined ρ and seeds with a defined per-seed value) and ``role``
    (``primary``, ``description`` or ``beside``), and ``untested``: for a primary row,
    why its test across seeds cannot say anything (``"too few seeds"`` below
    :data:`~sadrl.analysis.stats.MIN_SEEDS`, ``"no variance"``; its interval and p are
    then NaN), else ``""``. ``frame`` needs ``run_id``, ``lam`` and ``seed``.
    """
    missing = [c for c in ("run_id", "lam", "seed", entropy, deception) if c not in frame.columns]
    if missing:
        raise KeyError(f"episode table lacks column(s) {missing}")
    keys = _model_keys(frame)
    data = frame[list(dict.fromkeys([*keys, "lam", "seed", entropy, deception]))]
    data = data.dropna(subset=["lam", entropy, deception])
    models = within_model_correlations(data, entropy, deception)
    cluster = "seed cluster bootstrap"  # the partial row's interval
    rows = []

    def primary(
        scope: str, name: str, part: pd.DataFrame, fn: Callable[[pd.DataFrame], float]
    ) -> None:
        used = part[part["rho"].notna()]
        per_seed = np.array([fn(group) for _, group in used.groupby("seed", sort=True)])
        per_seed = per_seed[np.isfinite(per_seed)]
        boot_lo, boot_hi = cluster_bootstrap_ci(part, "seed", fn, n_boot=n_boot, seed=seed)
        untested = untested_reason(per_seed)
        _, lo, hi = (np.nan, np.nan, np.nan) if untested else mean_ci(per_seed)
        rows.append(
            {
                "scope": scope,
                "statistic": name,
                "rho": fn(part),
                "ci_lo": lo,
                "ci_hi": hi,
                "ci_method": "Student t across seeds",
                "boot_lo": boot_lo,
                "boot_hi": boot_hi,
                "p": _t_p(per_seed),
                "p_tost": tost_p(per_seed, margin),
                "n": int(part["n"].sum()),
                "n_models": len(used),
                "n_seeds": len(per_seed),
                "role": "primary",
                "untested": untested,
            }
        )

    for lam, part in models.groupby("lam", sort=True):
        primary(f"λ={lam:g}", "mean within-model ρ", part, _mean_rho)
    primary("stratified", "mean over λ of mean within-model ρ", models, _stratified_rho)

    x, y, z = (data[c].to_numpy(dtype=float) for c in (entropy, deception, "lam"))
    rho, p = spearman(x, y)
    lo, hi = bootstrap_ci(
        lambda idx: spearman(x[idx], y[idx])[0], len(data), n_boot=n_boot, seed=seed
    )
    common = {"n": len(data), "n_models": len(models), "n_seeds": data["seed"].nunique()}
    rows.append(
        {
            "scope": "pooled",
            "statistic": "Spearman ρ over all episodes",
            "rho": rho,
            "ci_lo": lo,
            "ci_hi": hi,
            "ci_method": "episode bootstrap (description, not a test)",
            "boot_lo": lo,
            "boot_hi": hi,
            "p": p,
            "p_tost": np.nan,
            **common,
            "role": "description",
            "untested": "",
        }
    )

    def partial(d: pd.DataFrame) -> float:
        return partial_spearman(
            d[entropy].to_numpy(dtype=float),
            d[deception].to_numpy(dtype=float),
            d["lam"].to_numpy(dtype=float),
        )[0]

    rho, p = partial_spearman(x, y, z)
    lo, hi = cluster_bootstrap_ci(data, "seed", partial, n_boot=n_boot, seed=seed)
    rows.append(
        {
            "scope": "partial (λ)",
            "statistic": "partial Spearman ρ on λ over all episodes",
            "rho": rho,
            "ci_lo": lo,
            "ci_hi": hi,
            "ci_method": cluster,
            "boot_lo": lo,
            "boot_hi": hi,
            "p": p,
            "p_tost": np.nan,
            **common,
            "role": "beside",
            "untested": "",
        }
    )
    return pd.DataFrame(rows)
