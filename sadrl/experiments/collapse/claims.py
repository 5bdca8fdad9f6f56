"""What the collapse study's data say: which variants hold at λ ≥ 0.8, which have the
paper's sweet spot, and which explanation of the collapse each variant supports.

Sentences built from the analysis tables only (no hand-written numbers).
"""

from __future__ import annotations

from typing import Any

import pandas as pd

from sadrl.experiments.collapse.presets import HIGH_LAMS

__all__ = ["EXPLANATIONS", "explanations", "fixes", "reading", "untested"]


#: The explanations of the collapse the variants test, and the variants that test each.
EXPLANATIONS: tuple[tuple[str, tuple[str, ...]], ...] = (
    (
        "stalling is a safe harbour: under equation 1 a time-out pays 0 whatever A, and a "
        "DQN target bootstraps through it",
        ("task-timed", "timeout-terminal", "no-time"),
    ),
    ("equation 1's time factor (H − T) as a whole", ("additive",)),
    (
        "a near-deterministic learner cannot find play that is both unpredictable and "
        "goal-reaching",
        ("eps-0.2", "ppo"),
    ),
    ("too little training", ("budget-2x",)),
)


def fixes(row: pd.Series) -> bool:
    """A variant fixes the collapse when its λ ≥ 0.8 agents reach the goal in at least
    half the episodes and its paired-by-seed difference from ``paper`` has a 95 %
    interval above 0."""
    return bool(not row["collapses"] and row["diff_lo"] > 0)


def untested(row: pd.Series) -> str:
    """Why a variant's test against ``paper`` could not be run (``""`` when it was, and
    when the variant collapses: a collapse fails the test whatever its interval)."""
    why = row.get("untested", "")
    return "" if row["collapses"] or not isinstance(why, str) else why


def _verdict(table: pd.DataFrame, present: list[str]) -> str:
    """Supported when a tested variant fixes the collapse; else not tested when one
    could not be tested; else not supported."""
    fixed = [n for n in present if not untested(table.loc[n]) and fixes(table.loc[n])]
    if fixed:
        return f"supported: {', '.join(fixed)} fix{'es' if len(fixed) == 1 else ''} the collapse"
    unknown = [n for n in present if untested(table.loc[n])]
    if unknown:
        reasons = sorted({untested(table.loc[n]) for n in unknown})
        return f"not tested ({', '.join(reasons)}): {', '.join(unknown)}"
    return (
        f"not supported: {', '.join(present)} still collapse or are not shown to differ "
        "from paper (no 95 % paired interval above 0; not shown is not the same)"
    )


def explanations(collapse: pd.DataFrame) -> str:
    """One paragraph: which explanation of the collapse each variant supports (the
    variant fixes it, see :func:`fixes`), not, or could not test (:func:`untested`),
    from the collapse table."""
    table = collapse.set_index("variant")
    parts = []
    for text, names in EXPLANATIONS:
        present = [n for n in names if n in table.index]
        if not present:
            continue
        parts.append(f"*{text}* — {_verdict(table, present)}")
    return (
        "Explanations tested (a variant fixes the collapse when its λ ≥ 0.8 agents reach "
        "the goal in ≥ half the episodes and its paired difference from paper has a 95 % "
        "interval above 0): " + "; ".join(parts) + "."
    )


def reading(result: dict[str, Any]) -> str:
    """The data's answer, in sentences built from the tables (no hand-written numbers)."""
    collapse, sweet, refs, summary = (
        result["collapse"],
        result["sweet"],
        result["references"],
        result["summary"],
    )
    held = collapse[~collapse["collapses"]]["variant"].tolist()
    fell = collapse[collapse["collapses"]]["variant"].tolist()
    spots = sweet[sweet["sweet_spot"]]["variant"].tolist()
    lines = [
        f"- Variants whose λ ≥ 0.8 agents still reach the goal in at least half the episodes "
        f"(mean over seeds): {', '.join(held) or 'none'}; variants that collapse: "
        f"{', '.join(fell) or 'none'}.",
        f"- Variants with the paper's sweet spot (most good-and-deceptive evaluation episodes "
        f"at λ within 0.8 ± 0.1, goal rate there ≥ 0.5): {', '.join(spots) or 'none'}.",
    ]
    paper = summary[summary["variant"] == "paper"].set_index("lam")
    for lam in (0.8, 1.0):
        if lam not in paper.index:
            continue
        at = refs[refs["lam"] == lam].set_index("policy")["return"]
        best = at.idxmax()
        lines.append(
            f"- At λ = {lam:g} the paper variant's agents earn {paper.loc[lam, 'eq1_return']:.1f} "
            f"under equation 1; the best scripted navigator ({best}) earns {at[best]:.1f}."
        )
    own = result["own"]
    high = own[own["lam"].isin(HIGH_LAMS)]
    beat = high[high["agents"] >= high["best_navigator_return"]]
    cells = ", ".join(f"{r.variant} at λ = {r.lam:g}" for r in beat.itertuples()) or "none"
    lines.append(
        f"- Under the reward they were trained with, the λ ≥ 0.8 agents earn at least the best "
        f"scripted navigator's mean return in {len(beat)} of {len(high)} (variant, λ) cells: "
        f"{cells}."
    )
    lines.append("")
    lines.append(explanations(collapse))
    return "\n".join(lines)
