"""Building blocks of the reproduction reports: Markdown tables, intervals, claims, and
what the studies' figures share (pyplot imported only when a figure is drawn, λ colours)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "Claim",
    "ci_cell",
    "claims_table",
    "combine",
    "fmt_ci",
    "fmt_p",
    "lam_colours",
    "machine_line",
    "markdown_table",
    "p_phrase",
    "pyplot",
    "save_figure",
    "tests_line",
]


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims and what this run says about it.

    ``untested`` says why the test behind the claim could not say anything (e.g. "too
    few seeds", :func:`~sadrl.analysis.stats.untested_reason`); such a claim is "not
    tested", never supported (``supported`` is then False whatever was passed).
    """

    claim: str
    supported: bool
    evidence: str
    untested: str = ""

    def __post_init__(self) -> None:
        if self.untested:  # a test without power supports nothing
            object.__setattr__(self, "supported", False)

    @property
    def verdict(self) -> str:
        """``supported``, ``not supported`` or ``not tested (<why>)``."""
        if self.untested:
            return f"not tested ({self.untested})"
        return "supported" if self.supported else "**not supported**"


def combine(checks: Sequence[tuple[bool, str]]) -> tuple[bool, str]:
    """All of ``checks`` (each: whether it holds, and why it could not be tested, ``""``
    when it was) as one claim's ``(supported, untested)``: a tested check that fails
    makes the claim not supported; otherwise an untested one makes it not tested (the
    first reason); otherwise it is supported."""
    if any(not ok and not why for ok, why in checks):
        return False, ""
    reasons = [why for _, why in checks if why]
    return (not reasons, reasons[0] if reasons else "")


def fmt_ci(mean: float, lo: float, hi: float, digits: int = 3) -> str:
    """``mean [lo, hi]``; just the mean when the interval is undefined or has no width
    (values with no spread: a "[0.80, 0.80]" would claim a certainty they do not give)."""
    if np.isnan(lo) or np.isnan(hi) or lo == hi:
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def ci_cell(row: pd.Series, column: str, digits: int = 3) -> str:
    """:func:`fmt_ci` of ``column`` and its ``_lo``/``_hi`` companions in a summary row."""
    return fmt_ci(row[column], row[f"{column}_lo"], row[f"{column}_hi"], digits)


def fmt_p(p: float, untested: str = "") -> str:
    """A p value to two significant digits; ``untested`` (why the test could not say
    anything, e.g. "too few seeds") in its place when given; ``—`` where there is no p."""
    if untested:
        return untested
    return "—" if p is None or np.isnan(p) else f"{p:.2g}"


def tests_line(raw: pd.Series, adjusted: pd.Series, families: str, *, stated: str = "") -> str:
    """One line on a table's multiplicity: how many tests it holds (the finite ``raw``
    p), how many are below 0.05 raw and after Holm (``adjusted``) within ``families``
    (what one family is), and what in the report was stated before the runs (``stated``;
    empty: nothing of this table was, so it is exploratory)."""
    n, below, after = int(raw.notna().sum()), int((raw < 0.05).sum()), int((adjusted < 0.05).sum())
    kind = f"Pre-stated: {stated}." if stated else "Exploratory: none was stated before the runs."
    return f"{n} tests, {below} at p < 0.05 raw and {after} after Holm within {families}. {kind}"


def p_phrase(name: str, p: float, untested: str = "") -> str:
    """``paired p = 0.012`` in a claim's numbers, or why there is none (``paired p: too
    few seeds``); ``paired p = —`` where there is no p and no reason."""
    return f"{name}: {untested}" if untested else f"{name} = {fmt_p(p)}"


def machine_line(out: Path, seconds: float) -> str:
    """The report's wall-time line, read from ``out/reproduce.json``: minutes summed over
    every invocation, the cores and the highest 1-minute load recorded, and whether that
    was alone (load at most the cores) or beside other work. Never a hard-coded machine."""
    import json

    meta = out / "reproduce.json"
    runs = json.loads(meta.read_text())["invocations"] if meta.is_file() else []
    cpus = max([r.get("cpus") or 0 for r in runs] or [0])
    loads = [r["load_max"] for r in runs if r.get("load_max") is not None]
    line = f"- Wall time: {seconds / 60:.1f} min, every invocation summed"
    if not cpus:
        return line + " (no machine recorded)."
    line += f", on {cpus} CPU cores"
    if loads:
        load = max(loads)
        alone = "alone" if load <= cpus else "beside other work"
        line += f" (highest 1-minute load {load:.1f}: {alone})"
    return line + "."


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


def pyplot() -> Any:
    """matplotlib's pyplot, imported when a figure is drawn (so importing a study stays
    light; the entry points choose the Agg backend)."""
    import matplotlib.pyplot as plt

    return plt


def lam_colours(lams: Sequence[float]) -> dict[float, tuple]:
    """One viridis colour per λ, spread over the λs' range (the studies' λ legend)."""
    cmap = pyplot().get_cmap("viridis")
    span = max(lams) - min(lams) or 1.0
    return {lam: cmap((lam - min(lams)) / span) for lam in lams}


def save_figure(fig: Figure, path: Path) -> str:
    """Save ``fig`` as PNG at ``path`` (atomically via rename) and return the file name."""
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)
    tmp.replace(path)
    return path.name
