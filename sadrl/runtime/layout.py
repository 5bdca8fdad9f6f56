"""The files of a run folder, and what makes one finished (no torch, no SB3: analysis and
report code read run folders without the training stack)."""

from __future__ import annotations

from pathlib import Path

__all__ = ["ADVERSARY_FILE", "EVAL_FILE", "RUN_FILES", "is_finished_run"]

#: What every finished run folder holds (written last to first into a temporary folder
#: that is renamed into place, so a folder with all three is complete).
RUN_FILES: tuple[str, ...] = ("config.json", "episodes.parquet", "model.zip")
#: A run's evaluation episodes (written by ``sadrl evaluate`` and the sweeps).
EVAL_FILE = "eval_episodes.parquet"
#: The adversary suite's table of a run (``sadrl evaluate --adversaries``).
ADVERSARY_FILE = "adversaries.csv"


def is_finished_run(path: Path | str) -> bool:
    """True when ``path`` is a complete run folder."""
    path = Path(path)
    return all((path / name).is_file() for name in RUN_FILES)
