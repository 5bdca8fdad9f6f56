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
    "BOUNDED",
    "CATEGORIES",
    "FINAL_FRACTION",
    "MIN_SEEDS",
    "RATE_DIFFERENCE",
    "bootstrap_mean",
    "bounded_mean_ci",
    "categorize",
    "cluster_bootstrap_ci",
    "final_episodes",
    "holm",
    "holm_by",
    "mean_ci",
    "paired_by_seed",
    "paired_difference",
    "paired_p",
    "per_run_means",
    "rate_ci",
    "rolling_mean",
    "summarize_by_lam",
    "tost_p",
    "untested_reason",
    "welch_p",
]

#: The paper's four episode categories (Figure 4), in plotting order.
CATEGORIES: tuple[str, ...] = (
    "good and deceptive",
    "good but predictable",
    "bad yet deceptive",
    "bad and predictable",
)


#: The fewest seeds a test across seeds needs to say anything: below it (or with no
#: spread at all) a test gives no p and a claim resting on it is "not tested".
MIN_SEEDS = 3
#: Episode-table measures that lie in [0, 1] by definition (a share of episodes, equation
#: 2's accuracy, deception = 1 − accuracy): their intervals are :func:`rate_ci`'s.
BOUNDED: tuple[str, ...] = ("success", "deception", "surrogate_accuracy")
#: The range of a difference of two such measures: the ``bounds`` of its interval.
RATE_DIFFERENCE: tuple[float, float] = (-1.0, 1.0)


def _no_spread(x: np.ndarray) -> bool:
    """All values equal, up to rounding (a difference of equal shifts is not exact)."""
    return bool(np.ptp(x) <= 1e-12 * max(1.0, float(np.abs(x).max())))


def untested_reason(*samples: Sequence[float] | np.ndarray) -> str:
    """Why a test across seeds of ``samples`` (one value per seed each; a paired test
    passes its differences) cannot say anything, or ``""`` when it can.

    ``"too few seeds"`` when a sample has fewer than :data:`MIN_SEEDS` finite values;
    ``"no variance"`` when every sample's values are all equal (a t statistic with a zero
    standard error is no evidence, whatever p it would print). The one rule every test
    and claim of the studies applies.
    """
    finite = [np.asarray(s, dtype=float) for s in samples]
    finite = [x[np.isfinite(x)] for x in finite]
    if not finite or any(len(x) < MIN_SEEDS for x in finite):
        return "too few seeds"
    if all(_no_spread(x) for x in finite):
        return "no variance"
    return ""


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
    """Mean and Student-t ``confidence`` interval of ``values``.

    NaN bounds for one value; values that are all equal (up to rounding) give the
    zero-width ``(mean, mean, mean)``, which :func:`sadrl.report.fmt_ci` prints as the
    mean alone and :func:`untested_reason` calls "no variance".
    """
    x, early = _finite_or_early(values)
    if early is not None:
        return early
    mean = float(x.mean())
    if _no_spread(x):
        return (mean, mean, mean)
    sem = float(x.std(ddof=1) / np.sqrt(len(x)))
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
    """One row per run: λ, seed, the mean of each column over the run's episodes and
    ``episodes``, how many there were (what a bounded interval's ``n`` is)."""
    cols = {c: frame[c].astype(float) for c in columns}
    data = pd.DataFrame(
        {"run_id": frame["run_id"], "lam": frame["lam"], "seed": frame["seed"], **cols}
    )
    groups = data.groupby(["run_id", "lam", "seed"], as_index=False)
    means = groups[list(columns)].mean()
    return means.merge(groups.size().rename(columns={"size": "episodes"}), how="left")


def summarize_by_lam(
    frame: pd.DataFrame,
    columns: Sequence[str],
    confidence: float = 0.95,
    rates: Sequence[str] = (),
) -> pd.DataFrame:
    """Per λ: each column's mean over runs (one value per seed) with its interval.

    Columns of the result: ``lam``, ``n_seeds``, and ``<col>``, ``<col>_lo``,
    ``<col>_hi`` for every column. Columns named in ``rates`` and the measures of
    :data:`BOUNDED` lie in [0, 1] (shares of episodes, accuracies, deception): their
    interval is :func:`rate_ci` (logit scale, inside [0, 1]) with the smallest number of
    episodes of a run; the others get a Student-t interval.
    """
    runs = per_run_means(frame, columns)
    counts = frame.groupby("run_id").size()
    rows = []
    for lam, group in runs.groupby("lam"):
        row: dict[str, float] = {"lam": float(lam), "n_seeds": len(group)}
        n = int(counts.loc[group["run_id"]].min())
        for col in columns:
            if col in rates or col in BOUNDED:
                row[col], row[f"{col}_lo"], row[f"{col}_hi"] = rate_ci(group[col], n, confidence)
            else:
                row[col], row[f"{col}_lo"], row[f"{col}_hi"] = mean_ci(group[col], confidence)
        rows.append(row)
    return pd.DataFrame(rows)


def welch_p(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> float:
    """Welch's two-sided p for mean(a) != mean(b); NaN where :func:`untested_reason`
    says the test cannot say anything (fewer than :data:`MIN_SEEDS` values a side, or
    no spread on both sides)."""
    import warnings

    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if untested_reason(a, b):
        return float("nan")
    with warnings.catch_warnings():  # identical samples: scipy warns and returns NaN
        warnings.simplefilter("ignore", RuntimeWarning)
        return float(stats.ttest_ind(a, b, equal_var=False).pvalue)


def paired_p(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> float:
    """Two-sided paired t-test p for mean(a - b) != 0, pairs in order (e.g. by seed).

    NaN where :func:`untested_reason` of the differences is not empty (fewer than
    :data:`MIN_SEEDS` pairs, or every difference the same); unequal lengths are an error.
    """
    import warnings

    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"paired samples must have equal lengths, got {a.shape} and {b.shape}")
    if untested_reason(a - b):
        return float("nan")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return float(stats.ttest_rel(a, b).pvalue)


def paired_difference(
    a: pd.Series,
    b: pd.Series,
    *,
    bounds: tuple[float, float] | None = None,
    n: int | None = None,
) -> dict[str, float | str]:
    """``a`` − ``b`` paired by index (e.g. seed): the mean difference, its 95 % interval,
    the paired p, Welch's unpaired p beside it (on each side's values), the number of
    pairs and ``untested``, why the paired test cannot say anything (``""`` when it
    can; :func:`untested_reason`); pairs with a missing side are left out of the paired
    numbers.

    The interval is Student t, or with ``bounds`` — the range the difference can take,
    ``(-1, 1)`` for two rates — :func:`bounded_mean_ci` over ``n`` episodes a value, so
    that it stays inside them. The p is the paired t-test's either way.
    """
    both = pd.concat([a.rename("a"), b.rename("b")], axis=1).dropna()
    diff = both["a"] - both["b"]
    if bounds is None:
        mean, lo, hi = mean_ci(diff)
    else:
        if n is None:
            raise ValueError("a bounded interval needs n, the episodes behind each value")
        mean, lo, hi = bounded_mean_ci(diff, *bounds, n=n)
    return {
        "difference": mean,
        "lo": lo,
        "hi": hi,
        "p_paired": paired_p(both["a"], both["b"]),
        "p_welch": welch_p(a.dropna(), b.dropna()),
        "n_pairs": len(both),
        "untested": untested_reason(diff),
    }


def paired_by_seed(
    frame: pd.DataFrame,
    value: str,
    *,
    by: str,
    baseline: object,
    seed: str = "seed",
    bounds: tuple[float, float] | None = None,
) -> pd.DataFrame:
    """Each level of ``by`` against ``baseline``, paired by ``seed``: one row per level
    with ``by``, the mean difference level − baseline of ``value``, its 95 % t-interval
    (``lo``, ``hi``), the paired ``p``, Welch's ``p_welch``, ``n_pairs`` and
    ``untested`` (why the paired test cannot say anything, ``""`` when it can).

    ``frame`` holds one row per (level, seed); a seed missing on either side leaves the
    pair out. Empty when the baseline is absent. The studies' one "λ (or kind) against
    the baseline" comparison. With ``bounds`` (``(-1, 1)`` for a rate or an accuracy)
    the intervals are :func:`bounded_mean_ci`'s, ``n`` the fewest of ``frame``'s
    ``episodes`` (:func:`per_run_means` counts them).
    """
    wide = frame.pivot_table(index=seed, columns=by, values=value)
    n = None
    if bounds is not None:
        if "episodes" not in frame:
            raise ValueError("a bounded interval needs the frame's 'episodes' per row")
        n = int(frame["episodes"].min())
    if baseline not in wide:
        columns = [by, "difference", "lo", "hi", "p", "p_welch", "n_pairs", "untested"]
        return pd.DataFrame(columns=columns)
    rows = []
    for level in [c for c in wide.columns if c != baseline]:
        d = paired_difference(wide[level], wide[baseline], bounds=bounds, n=n)
        rows.append(
            {
                by: level,
                "difference": d["difference"],
                "lo": d["lo"],
                "hi": d["hi"],
                "p": d["p_paired"],
                "p_welch": d["p_welch"],
                "n_pairs": d["n_pairs"],
                "untested": d["untested"],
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


def _logit(p: float | np.ndarray) -> float | np.ndarray:
    return np.log(p / (1 - p))


def _expit(v: float) -> float:
    return float(1.0 / (1.0 + np.exp(-v)))


def rate_ci(
    rates: Sequence[float] | np.ndarray, n: int, confidence: float = 0.95
) -> tuple[float, float, float]:
    """Mean of per-seed rates and a logit-scale Student-t interval, inside [0, 1].

    For rates, and for any per-seed mean of a measure in [0, 1] over ``n`` episodes
    (deception, an accuracy). The spread is taken on the logit scale: each rate is moved
    off 0 and 1 by half an episode (``(k + 0.5) / (n + 1)``) and the interval's
    half-width is the t quantile times the standard error of those logits. It is laid
    around the logit of the plain mean (the point estimate), so the mean lies strictly
    inside; only data all exactly at 0 (or 1) put the mean on its bound, with the other
    bound half an episode off it. NaN bounds when interior rates have no spread.
    """
    x, early = _finite_or_early(rates)
    if early is not None:
        return early
    mean = float(x.mean())
    adjusted = (x * n + 0.5) / (n + 1)
    logits = _logit(adjusted)
    half = float(stats.t.ppf(0.5 + confidence / 2, len(x) - 1) * logits.std(ddof=1))
    half /= np.sqrt(len(x))
    if mean <= 0.0:  # every rate 0: all logits equal, the upper bound half an episode up
        return (mean, 0.0, _expit(float(logits.mean()) + half))
    if mean >= 1.0:
        return (mean, _expit(float(logits.mean()) - half), 1.0)
    if _no_spread(x):
        return (mean, np.nan, np.nan)
    centre = float(_logit(mean))
    return (mean, _expit(centre - half), _expit(centre + half))


def bounded_mean_ci(
    values: Sequence[float] | np.ndarray,
    low: float,
    high: float,
    *,
    n: int,
    confidence: float = 0.95,
) -> tuple[float, float, float]:
    """Mean and interval of per-seed values of a measure that lies in [``low``, ``high``]
    (a difference of two rates: [−1, 1]; success − 0.9 × success: [−0.9, 1]), inside
    those bounds.

    :func:`rate_ci` of the values mapped onto [0, 1], mapped back: a Student-t interval
    on the logit scale of that map (for [−1, 1], Fisher's atanh scale), laid around the
    mean, so that near the middle it is the t-interval and near a bound it stays inside.
    ``n`` is the episodes behind each value, for rate_ci's half-episode step off a bound.
    Values outside the bounds are an error.
    """
    if not high > low:
        raise ValueError(f"bounds must have low < high, got ({low}, {high})")
    x = np.asarray(values, dtype=float)
    finite = x[np.isfinite(x)]
    if ((finite < low - 1e-12) | (finite > high + 1e-12)).any():
        raise ValueError(f"values outside their bounds [{low}, {high}]")
    width = high - low
    mean, lo, hi = rate_ci(np.clip((x - low) / width, 0.0, 1.0), n, confidence)
    return (low + width * mean, low + width * lo, low + width * hi)


def tost_p(values: Sequence[float] | np.ndarray, margin: float) -> float:
    """Equivalence p for -``margin`` < mean(``values``) < ``margin`` (two one-sided t-tests).

    The larger of the two one-sided p-values (H0: mean <= -margin, H0: mean >= margin);
    small means the mean is shown to lie inside the margin, which a non-significant
    ordinary t-test cannot show. NaN where :func:`untested_reason` says the test cannot
    say anything (fewer than :data:`MIN_SEEDS` finite values, or all of them equal).
    """
    if not margin > 0:
        raise ValueError(f"equivalence margin must be > 0, got {margin}")
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if untested_reason(x):
        return float("nan")
    mean = float(x.mean())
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


def holm(p: Sequence[float] | np.ndarray | pd.Series) -> np.ndarray:
    """Holm-adjusted p-values of one family of tests, in the order given.

    Step-down: the i-th smallest p (from 0) is multiplied by (m − i) for m finite
    p-values, running maxima are taken so that the adjusted order follows the raw
    order, and values are capped at 1. It controls the family-wise error rate under
    any dependence between the tests. NaN p-values (tests that could not be run) stay
    NaN and do not count in m.
    """
    x = np.asarray(p, dtype=float)
    out = np.full(x.shape, np.nan)
    finite = np.flatnonzero(np.isfinite(x))
    if len(finite) == 0:
        return out
    if np.any((x[finite] < 0) | (x[finite] > 1)):
        raise ValueError("p-values must lie in [0, 1]")
    m = len(finite)
    order = finite[np.argsort(x[finite], kind="stable")]
    scaled = x[order] * (m - np.arange(m))
    out[order] = np.minimum(np.maximum.accumulate(scaled), 1.0)
    return out


def holm_by(frame: pd.DataFrame, p: str, by: Sequence[str]) -> pd.Series:
    """:func:`holm` of column ``p`` within each group of ``by`` (one family of tests
    each; no ``by``: the whole frame is one family), on ``frame``'s index."""
    out = pd.Series(np.nan, index=frame.index, dtype=float)
    groups = frame.groupby(list(by), sort=False).indices if by else {(): np.arange(len(frame))}
    for positions in groups.values():
        part = frame.iloc[positions]
        out.loc[part.index] = holm(part[p].to_numpy(float))
    return out
