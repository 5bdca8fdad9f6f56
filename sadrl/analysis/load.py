"""Load finished run folders into one tidy DataFrame of episodes."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from sadrl.runtime.layout import EVAL_FILE, is_finished_run
from sadrl.runtime.storage import read_parquet
from sadrl.wrappers.recording import COLUMNS

__all__ = ["find_runs", "load_episodes"]

_FILES = {"train": "episodes.parquet", "eval": EVAL_FILE}


def find_runs(root: Path | str) -> list[Path]:
    """Every finished run folder at or below ``root`` (half-written ones are never seen)."""
    root = Path(root)
    if is_finished_run(root):
        return [root]
    return sorted(p.parent for p in root.rglob("config.json") if is_finished_run(p.parent))


def load_episodes(root: Path | str, phase: str = "train") -> pd.DataFrame:
    """All ``phase`` (``"train"`` or ``"eval"``) episode rows of the runs under ``root``."""
    name = _FILES[phase]
    frames = [read_parquet(run / name) for run in find_runs(root) if (run / name).is_file()]
    if not frames:
        return pd.DataFrame(columns=list(COLUMNS))
    frame = pd.concat(frames, ignore_index=True)
    for col in COLUMNS:  # tables written before a column existed read it as missing
        if col not in frame:
            frame[col] = float("nan")
    return frame
