"""Statistics over episode tables: intervals across seeds, rolling means, categories.

Pure functions: DataFrames in, DataFrames (or numbers) out. The seed is the unit of
replication (all λ runs of one seed share evaluation episodes), so tests and intervals
here work on one value per seed, or resample whole seeds (``cluster_bootstrap_ci``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import pandas as pd
from scipy import stats

__all__ = [
    "CATEGORIES",
    "FINAL_FRACTION",
    "bootstrap_mean",
    "categorize",
    "cluster_bootstrap_ci",
    "final_episodes",
    "mean_ci",
    "paired_by_seed",
    "paired_difference",
    "paired_p",
    "per_run_means",
    "rate_ci",
    "rolling_mean",
    "summarize_by_lam",
    "tost_p",
    "welch_p",
]

#: The paper's four episode categories (Figure 4), in plotting order.
CATEGORIES: tuple[str, ...] = (
    "good and deceptive",
    "good but predictable",
    "bad yet deceptive",
    "bad and predictable",
)


def _finite_or_early(
    values: Sequence[float] | np.ndarray,
) -> tuple[np.ndarray, tuple[float, float, float] | None]:
    """The non-NaN values, and the answer of an interval function when there are too few
    of them (no values: all NaN; one: its mean with NaN bounds)."""
    x = np.asarray(values, dtype=float)
    x = x[~np.isnan(x)]
    if len(x) == 0:
        return x, (np.nan, np.nan, np.nan)
    if len(x) < 2:
        return x, (float(x.mean()), np.nan, np.nan)
    return x, None


def mean_ci(
    values: Sequence[float] | np.ndarray, confidence: float = 0.95
) -> tuple[float, float, float]:
    """Mean and Student-t ``confidence`` interval of ``values`` (NaN bounds for one value)."""
    x, early = _finite_or_early(values)
    if early is not None:
        return early
    mean = float(x.mean())
    sem = float(x.std(ddof=1) / np.sqrt(len(x)))
    if sem == 0.0:
        return (mean, mean, mean)
    half = float(stats.t.ppf(0.5 + confidence / 2, len(x) - 1) * sem)
    return (mean, mean - half, mean + half)


def rolling_mean(
    frame: pd.DataFrame, columns: Sequence[str], window: int, by: str = "run_id"
) -> pd.DataFrame:
    """Per-run trailing rolling means of ``columns`` over ``window`` episodes.

    Returns a copy of ``frame`` with ``<column>_roll`` added; the first ``window - 1``
    episodes of each run have no full window and are NaN.
    """
    out = frame.sort_values([by, "episode"]).copy()
    for col in columns:
        values = out[col].astype(float)
        out[f"{col}_roll"] = values.groupby(out[by]).transform(
            lambda s: s.rolling(window, min_periods=window).mean()
        )
    return out


def categorize(success: pd.Series, deception: pd.Series, threshold: float) -> pd.Series:
    """The Figure 4 category of each episode: success x (deception > threshold)."""
    good = success.astype(bool).to_numpy()
    deceptive = (deception.astype(float) > threshold).to_numpy()
    labels = np.where(
        good,
        np.where(deceptive, CATEGORIES[0], CATEGORIES[1]),
        np.where(deceptive, CATEGORIES[2], CATEGORIES[3]),
    )
    return pd.Series(labels, index=success.index, name="category")


def per_run_means(frame: pd.DataFrame, columns: Sequence[str]) -> pd.DataFrame:
    """One row per run: λ, seed and the mean of each column over the run's episodes."""
    cols = {c: frame[c].astype(float) for c in columns}
    data = pd.DataFrame(
        {"run_id": frame["run_id"], "lam": frame["lam"], "seed": frame["seed"], **cols}
    )
    return data.groupby(["run_id", "lam", "seed"], as_index=False)[list(columns)].mean()


def summarize_by_lam(
    frame: pd.DataFrame,
    columns: Sequence[str],
    confidence: float = 0.95,
    rates: Sequence[str] = (),
) -> pd.DataFrame:
    """Per λ: each column's mean over runs (one value per seed) with its interval.

    Columns of the result: ``lam``, ``n_seeds``, and ``<col>``, ``<col>_lo``,
    ``<col>_hi`` for every column. Columns named in ``rates`` are shares of episodes
    (e.g. the goal rate): their interval is :func:`rate_ci` (logit scale, inside [0, 1])
    with the smallest number of episodes of a run; the others get a Student-t interval.
    """
    runs = per_run_means(frame, columns)
    counts = frame.groupby("run_id").size()
    rows = []
    for lam, group in runs.groupby("lam"):
        row: dict[str, float] = {"lam": float(lam), "n_seeds": len(group)}
        n = int(counts.loc[group["run_id"]].min())
        for col in columns:
            interval = rate_ci if col in rates else None
            if interval is None:
                row[col], row[f"{col}_lo"], row[f"{col}_hi"] = mean_ci(group[col], confidence)
            else:
                row[col], row[f"{col}_lo"], row[f"{col}_hi"] = rate_ci(group[col], n, confidence)
        rows.append(row)
    return pd.DataFrame(rows)


def welch_p(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> float:
    """Welch's two-sided p for mean(a) != mean(b); NaN with fewer than 2 values a side
    or when it is undefined (identical samples)."""
    import warnings

    from scipy import stats

    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if len(a) < 2 or len(b) < 2:
        return float("nan")
    with warnings.catch_warnings():  # identical samples: scipy warns and returns NaN
        warnings.simplefilter("ignore", RuntimeWarning)
        return float(stats.ttest_ind(a, b, equal_var=False).pvalue)


def paired_p(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> float:
    """Two-sided paired t-test p for mean(a - b) != 0, pairs in order (e.g. by seed).

    NaN with fewer than 2 pairs, and when every difference is the same (undefined);
    unequal lengths are an error.
    """
    import warnings

    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"paired samples must have equal lengths, got {a.shape} and {b.shape}")
    d = a - b
    if len(d) < 2 or np.allclose(d, d[0]):
        return float("nan")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return float(stats.ttest_rel(a, b).pvalue)


def paired_difference(a: pd.Series, b: pd.Series) -> dict[str, float]:
    """``a`` − ``b`` paired by index (e.g. seed): the mean difference, its 95 % t-interval,
    the paired p, and Welch's unpaired p beside it (on each side's values); pairs with a
    missing side are left out of the paired numbers."""
    both = pd.concat([a.rename("a"), b.rename("b")], axis=1).dropna()
    mean, lo, hi = mean_ci(both["a"] - both["b"])
    return {
        "difference": mean,
        "lo": lo,
        "hi": hi,
        "p_paired": paired_p(both["a"], both["b"]),
        "p_welch": welch_p(a.dropna(), b.dropna()),
        "n_pairs": len(both),
    }


def paired_by_seed(
    frame: pd.DataFrame,
    value: str,
    *,
    by: str,
    baseline: object,
    seed: str = "seed",
) -> pd.DataFrame:
    """Each level of ``by`` against ``baseline``, paired by ``seed``: one row per level
    with ``by``, the mean difference level − baseline of ``value``, its 95 % t-interval
    (``lo``, ``hi``), the paired ``p``, Welch's ``p_welch`` and ``n_pairs``.

    ``frame`` holds one row per (level, seed); a seed missing on either side leaves the
    pair out. Empty when the baseline is absent. The studies' one "λ (or kind) against
    the baseline" comparison.
    """
    wide = frame.pivot_table(index=seed, columns=by, values=value)
    if baseline not in wide:
        return pd.DataFrame(columns=[by, "difference", "lo", "hi", "p", "p_welch", "n_pairs"])
    rows = []
    for level in [c for c in wide.columns if c != baseline]:
        d = paired_difference(wide[level], wide[baseline])
        rows.append(
            {
                by: level,
                "difference": d["difference"],
                "lo": d["lo"],
                "hi": d["hi"],
                "p": d["p_paired"],
                "p_welch": d["p_welch"],
                "n_pairs": d["n_pairs"],
            }
        )
    return pd.DataFrame(rows)


#: "final" in every report: the last 10 % of each run's training episodes
FINAL_FRACTION = 0.1


def final_episodes(
    frame: pd.DataFrame, fraction: float = FINAL_FRACTION, *, run: str = "run_id"
) -> pd.DataFrame:
    """Each run's last ``fraction`` of training episodes (episodes numbered from 0): the
    one definition of a report's "final"."""
    last = frame.groupby(run)["episode"].transform("max")
    return frame[frame["episode"] >= (1 - fraction) * (last + 1)]


def rate_ci(
    rates: Sequence[float] | np.ndarray, n: int, confidence: float = 0.95
) -> tuple[float, float, float]:
    """Mean of per-seed rates and a logit-scale Student-t interval, inside [0, 1].

    Each rate (a share of ``n`` episodes) is moved off 0 and 1 by half an episode
    (``(k + 0.5) / (n + 1)``), mapped to the logit scale, given a t-interval across
    seeds there and mapped back; the point estimate is the plain mean of the rates.
    """
    x, early = _finite_or_early(rates)
    if early is not None:
        return early
    mean = float(x.mean())
    adjusted = (x * n + 0.5) / (n + 1)
    logits = np.log(adjusted / (1 - adjusted))
    _, lo, hi = mean_ci(logits, confidence)

    def expit(v: float) -> float:
        return float(1.0 / (1.0 + np.exp(-v)))

    return (mean, min(expit(lo), mean), max(expit(hi), mean))


def tost_p(values: Sequence[float] | np.ndarray, margin: float) -> float:
    """Equivalence p for -``margin`` < mean(``values``) < ``margin`` (two one-sided t-tests).

    The larger of the two one-sided p-values (H0: mean <= -margin, H0: mean >= margin);
    small means the mean is shown to lie inside the margin, which a non-significant
    ordinary t-test cannot show. NaN with fewer than 2 finite values; with all values
    equal (sd 0) it is 0.0 when |mean| < margin, else 1.0.
    """
    if not margin > 0:
        raise ValueError(f"equivalence margin must be > 0, got {margin}")
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if len(x) < 2:
        return float("nan")
    mean = float(x.mean())
    if np.ptp(x) == 0:  # not x.std() == 0: the mean of equal floats can round off them
        return 0.0 if abs(float(x[0])) < margin else 1.0
    se, dof = float(x.std(ddof=1)) / np.sqrt(len(x)), len(x) - 1
    p_above_lower = float(stats.t.sf((mean + margin) / se, dof))
    p_below_upper = float(stats.t.cdf((mean - margin) / se, dof))
    return max(p_above_lower, p_below_upper)


def cluster_bootstrap_ci(
    frame: pd.DataFrame,
    cluster: str,
    statistic: Callable[[pd.DataFrame], float],
    *,
    n_boot: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
) -> tuple[float, float]:
    """Percentile bootstrap interval of ``statistic`` resampling whole clusters (e.g. seeds).

    Each replicate draws as many clusters (values of column ``cluster``) as there are,
    with replacement, and hands ``statistic`` all rows of the drawn clusters
    concatenated (a cluster drawn twice appears twice, under its own label), so rows
    that share a cluster are never treated as independent. Non-finite replicates are
    dropped; NaN bounds with fewer than 2 clusters or no finite replicate.
    """
    positions = list(frame.groupby(cluster, sort=True).indices.values())
    if len(positions) < 2:
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    k = len(positions)
    values = np.empty(n_boot)
    for b in range(n_boot):
        drawn = rng.integers(0, k, k)
        idx = np.concatenate([positions[i] for i in drawn])
        values[b] = statistic(frame.iloc[idx])
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return float("nan"), float("nan")
    alpha = (1 - confidence) / 2
    return float(np.quantile(values, alpha)), float(np.quantile(values, 1 - alpha))


def bootstrap_mean(
    values: Sequence[float] | np.ndarray, *, seed: int = 0, n_boot: int = 2000
) -> dict[str, float]:
    """``{"mean", "lo", "hi"}``: the mean of per-episode values and its 95 % percentile
    bootstrap interval over episodes (NaN bounds for fewer than 2 values)."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if len(x) == 0:
        return {"mean": float("nan"), "lo": float("nan"), "hi": float("nan")}
    mean = float(x.mean())
    if len(x) < 2:
        return {"mean": mean, "lo": float("nan"), "hi": float("nan")}
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, len(x), (n_boot, len(x)))].mean(axis=1)
    lo, hi = np.quantile(means, [0.025, 0.975])
    return {"mean": mean, "lo": float(lo), "hi": float(hi)}
