"""Markdown building blocks for reproduction reports: tables, intervals, claims."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["Claim", "ci_cell", "claims_table", "fmt_ci", "markdown_table", "save_figure"]


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims and what this run says about it."""

    claim: str
    supported: bool
    evidence: str

    @property
    def verdict(self) -> str:
        """``supported`` or ``not supported``."""
        return "supported" if self.supported else "**not supported**"


def fmt_ci(mean: float, lo: float, hi: float, digits: int = 3) -> str:
    """``mean [lo, hi]`` (just the mean when the interval is undefined)."""
    if np.isnan(lo) or np.isnan(hi):
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def ci_cell(row: pd.Series, column: str, digits: int = 3) -> str:
    """:func:`fmt_ci` of ``column`` and its ``_lo``/``_hi`` companions in a summary row."""
    return fmt_ci(row[column], row[f"{column}_lo"], row[f"{column}_hi"], digits)


def markdown_table(frame: pd.DataFrame) -> str:
    """A GitHub-flavoured Markdown table of ``frame`` (values formatted as they are)."""

    def cell(value: object) -> str:
        return str(value).replace("|", "\\|")  # a literal pipe would end the cell

    header = "| " + " | ".join(cell(c) for c in frame.columns) + " |"
    rule = "|" + "|".join("---" for _ in frame.columns) + "|"
    rows = ["| " + " | ".join(cell(v) for v in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join([header, rule, *rows])


def claims_table(claims: Sequence[Claim], header: str = "paper's claim") -> str:
    """Claims (the paper's, by default) with a verdict and the numbers behind it."""
    frame = pd.DataFrame(
        [(c.claim, c.verdict, c.evidence) for c in claims],
        columns=[header, "this run", "numbers"],
    )
    return markdown_table(frame)


def save_figure(fig: Figure, path: Path) -> str:
    """Save ``fig`` as PNG at ``path`` (atomically via rename) and return the file name."""
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)
    tmp.replace(path)
    return path.name
