"""Compare two reproductions' tables: are the results the same?

Every CSV file that both folders hold (at any depth, run folders excluded) is compared
column by column: text columns must be equal, numbers equal within ``--tolerance``
(absolute); columns that time the computation (:data:`TIMINGS`) are not results and
are skipped. With ``--within-intervals`` a number of the second folder only has to lie
inside the first folder's 95 % interval where the table gives one (``X`` with
``X_lo``/``X_hi``, ``success_eval`` with ``success_lo_eval``/``success_hi_eval``, or a
row's ``ci_low``/``ci_high``, or ``lo``/``hi``) — the test of a
faster pipeline that changes training; numbers without an interval are still compared
with the tolerance. Interval columns themselves are not compared in that mode.

    python -m benchmarks.compare_reproductions runs/agw-before runs/agw-after
    python -m benchmarks.compare_reproductions results/agw runs/agw-fast --within-intervals

Exit code 0 when every shared table agrees, 1 when one differs (each difference is
printed), 2 for bad input.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

__all__ = ["Difference", "compare_folders", "compare_tables", "main"]

#: (lower, upper) column names of an interval, for a value column ``X`` (formatted)
_PAIRS = (("{}_lo", "{}_hi"), ("{}_low", "{}_high"))
#: interval columns that belong to a row's single value column
_ROW_PAIRS = (("ci_low", "ci_high"), ("lo", "hi"))
#: columns that time the computation (wall-clock seconds), not results: never compared
TIMINGS = frozenset({"seconds", "wall_seconds", "wall_time"})


@dataclass(frozen=True)
class Difference:
    """One disagreement: the table, the column, how many rows, and the largest gap."""

    table: str
    column: str
    rows: int
    worst: str

    def __str__(self) -> str:
        return f"{self.table}: {self.column}: {self.rows} row(s) differ (worst: {self.worst})"


def _tables(folder: Path) -> dict[str, Path]:
    return {
        p.relative_to(folder).as_posix(): p
        for p in folder.rglob("*.csv")
        if "runs" not in p.relative_to(folder).parts
    }


def _inserted(column: str, word: str) -> list[str]:
    """``column`` with ``_word`` put before each of its later parts: ``success_eval`` ->
    ``success_lo_eval`` (the summary tables' naming of a bound of ``success_eval``)."""
    parts = column.split("_")
    return ["_".join([*parts[:i], word, *parts[i:]]) for i in range(1, len(parts))]


def _interval(frame: pd.DataFrame, column: str) -> tuple[str, str] | None:
    for lo, hi in _PAIRS:
        if lo.format(column) in frame and hi.format(column) in frame:
            return lo.format(column), hi.format(column)
    for lo, hi in zip(_inserted(column, "lo"), _inserted(column, "hi"), strict=True):
        if lo in frame and hi in frame:
            return lo, hi
    for lo, hi in _ROW_PAIRS:
        values = [c for c in frame.columns if c not in {lo, hi} and _is_value(frame, c)]
        if lo in frame and hi in frame and values == [column]:
            return lo, hi
    return None


def _is_value(frame: pd.DataFrame, column: str) -> bool:
    """A measured number (not an interval bound, a count or a key such as λ or seed)."""
    keys = {"lam", "seed", "n_seeds", "seeds", "episodes", "checkpoint", "n_pairs", "n"}
    bounds = {c for pair in _ROW_PAIRS for c in pair}
    bounds |= {c for c in frame.columns if c.endswith(("_lo", "_hi", "_low", "_high"))}
    bounds |= {c for c in frame.columns if "_lo_" in c or "_hi_" in c}
    return (
        pd.api.types.is_numeric_dtype(frame[column])
        and column not in keys
        and column not in bounds
        and not pd.api.types.is_bool_dtype(frame[column])
    )


def compare_tables(
    name: str,
    a: pd.DataFrame,
    b: pd.DataFrame,
    *,
    tolerance: float = 0.0,
    within_intervals: bool = False,
) -> list[Difference]:
    """The differences between table ``a`` (the reference) and ``b``, row by row."""
    if list(a.columns) != list(b.columns):
        return [Difference(name, "columns", 0, f"{list(a.columns)} vs {list(b.columns)}")]
    if len(a) != len(b):
        return [Difference(name, "rows", abs(len(a) - len(b)), f"{len(a)} vs {len(b)}")]
    out = []
    skip = set()
    if within_intervals:
        skip = {c for col in a.columns if (iv := _interval(a, col)) for c in iv}
    for col in a.columns:
        if col in skip or col in TIMINGS:
            continue
        x, y = a[col], b[col]
        numeric = pd.api.types.is_numeric_dtype(x) and pd.api.types.is_numeric_dtype(y)
        if not numeric or pd.api.types.is_bool_dtype(x):
            bad = ~((x == y) | (x.isna() & y.isna()))
            if bad.any():
                i = int(np.flatnonzero(bad.to_numpy())[0])
                out.append(Difference(name, col, int(bad.sum()), f"{x.iloc[i]!r} vs {y.iloc[i]!r}"))
            continue
        xv, yv = x.to_numpy(float), y.to_numpy(float)
        both_nan = np.isnan(xv) & np.isnan(yv)
        iv = _interval(a, col) if within_intervals else None
        if iv is not None:
            lo, hi = a[iv[0]].to_numpy(float), a[iv[1]].to_numpy(float)
            ok = both_nan | ((yv >= lo - tolerance) & (yv <= hi + tolerance))
            ok |= np.isnan(lo) & (np.abs(xv - yv) <= tolerance)
        else:
            ok = both_nan | (np.abs(xv - yv) <= tolerance)
        if not ok.all():
            gap = np.where(ok, 0.0, np.abs(np.nan_to_num(xv - yv, nan=np.inf)))
            i = int(np.argmax(gap))
            out.append(Difference(name, col, int((~ok).sum()), f"{xv[i]!r} vs {yv[i]!r}"))
    return out


def compare_folders(
    a: Path, b: Path, *, tolerance: float = 0.0, within_intervals: bool = False
) -> tuple[list[str], list[Difference], list[str]]:
    """(tables compared, differences, tables only one folder holds)."""
    ta, tb = _tables(a), _tables(b)
    shared = sorted(set(ta) & set(tb))
    only = sorted(set(ta) ^ set(tb))
    diffs: list[Difference] = []
    for name in shared:
        diffs += compare_tables(
            name,
            pd.read_csv(ta[name]),
            pd.read_csv(tb[name]),
            tolerance=tolerance,
            within_intervals=within_intervals,
        )
    return shared, diffs, only


def main(argv: list[str] | None = None) -> int:
    """Command line: compare two reproduction folders; see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("reference", type=Path)
    parser.add_argument("other", type=Path)
    parser.add_argument("--tolerance", type=float, default=0.0, help="absolute (default 0)")
    parser.add_argument("--within-intervals", action="store_true")
    args = parser.parse_args(argv)
    for folder in (args.reference, args.other):
        if not folder.is_dir():
            print(f"compare_reproductions: error: {folder} is not a folder", file=sys.stderr)
            return 2
    shared, diffs, only = compare_folders(
        args.reference,
        args.other,
        tolerance=args.tolerance,
        within_intervals=args.within_intervals,
    )
    if not shared:
        print("compare_reproductions: error: the folders share no table", file=sys.stderr)
        return 2
    for d in diffs:
        print(d)
    for name in only:
        print(f"only in one folder: {name}")
    verdict = "differ" if diffs else "agree"
    print(f"{len(shared)} table(s) compared, {len(diffs)} difference(s): the results {verdict}")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
