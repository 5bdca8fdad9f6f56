"""Copies of the Sharks and Minnows smoke reproduction without its models, and the
caches :func:`sadrl.experiments.sam.finish` writes (for the study's tests)."""

from __future__ import annotations

from pathlib import Path

from conftest import without_models

from sadrl.experiments import sam

#: What a report writes besides the figures.
REPORT_FILES = ("report.md", "summary.csv", "checkpoints.csv", "paired.csv", "policy_std.csv")
#: What sam.finish caches for the report (patterns: the first match is the one removed).
CACHES = (
    sam.SCRIPTED_FILE,
    sam.TRAJECTORY_FILE,
    "entropy_control_lam0.5.parquet",
    "std_control.parquet",
    f"runs/*/{sam.DET_FILE}",
    f"runs/*/{sam.STD_FILE}",
)


def without_sam_models(src: Path, dst: Path) -> Path:
    """A copy of the reproduction ``src`` at ``dst`` without models or report files."""
    return without_models(src, dst, REPORT_FILES)


def caches(out: Path) -> dict[Path, bytes]:
    """The bytes of every cache under ``out``, by path."""
    return {p: p.read_bytes() for pattern in CACHES for p in sorted(out.glob(pattern))}
