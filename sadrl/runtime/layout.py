"""The files of a run folder, what makes one finished, and what its evaluation was made
with (no torch, no SB3: analysis and report code read run folders without the training
stack)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

__all__ = [
    "ADVERSARY_FILE",
    "EVAL_FILE",
    "EVAL_SETTINGS_FILE",
    "RUN_FILES",
    "DamagedRunWarning",
    "eval_is_current",
    "eval_settings",
    "is_damaged_run",
    "is_finished_run",
    "run_file_problems",
]

#: What every finished run folder holds (written last to first into a temporary folder
#: that is renamed into place, so a folder with all three is complete).
RUN_FILES: tuple[str, ...] = ("config.json", "episodes.parquet", "model.zip")
#: A run's evaluation episodes (written by ``sadrl evaluate`` and the sweeps).
EVAL_FILE = "eval_episodes.parquet"
#: The settings :data:`EVAL_FILE` was made with (episodes, deterministic, checkpoints, rows).
EVAL_SETTINGS_FILE = "eval_settings.json"
#: The adversary suite's table of a run (``sadrl evaluate --adversaries``).
ADVERSARY_FILE = "adversaries.csv"


class DamagedRunWarning(UserWarning):
    """Run folders whose files do not read back whole are built again."""


def _parquet_rows(path: Path) -> int | None:
    """The row count in a Parquet file's footer, or None when it does not read back (a
    truncated file has lost its footer): a cheap check, no column is read."""
    import pyarrow.parquet as pq

    try:
        return int(pq.read_metadata(path).num_rows)
    except Exception:  # pyarrow raises its own error types for a damaged file
        return None


def _reads_back(path: Path) -> bool:
    """Whether a run file reads back whole: JSON parses, Parquet has its footer; any other
    file (``model.zip``: an empty one stands for a model removed to share the results)
    only has to exist."""
    if path.suffix == ".json":
        try:
            json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, ValueError):
            return False
        return True
    if path.suffix == ".parquet":
        return _parquet_rows(path) is not None
    return True


def run_file_problems(path: Path | str) -> list[str]:
    """What keeps ``path`` from being a finished run: each of :data:`RUN_FILES` that is
    missing or does not read back (empty list: finished)."""
    path = Path(path)
    problems = []
    for name in RUN_FILES:
        if not (path / name).is_file():
            problems.append(f"{name} is missing")
        elif not _reads_back(path / name):
            problems.append(f"{name} does not read back")
    return problems


def is_finished_run(path: Path | str) -> bool:
    """True when ``path`` is a complete run folder: every file of :data:`RUN_FILES` is
    there and reads back whole (a truncated table is not a finished run)."""
    return not run_file_problems(path)


def is_damaged_run(path: Path | str) -> bool:
    """True when ``path`` is a run folder (a real folder holding some of
    :data:`RUN_FILES`) that is not finished: one whose files were damaged after it was
    built, which a sweep builds again."""
    path = Path(path)
    if path.is_symlink() or not path.is_dir():
        return False
    return any((path / n).exists() for n in RUN_FILES) and not is_finished_run(path)


def _settings_from_table(path: Path) -> dict[str, Any] | None:
    """The settings an evaluation written before :data:`EVAL_SETTINGS_FILE` was made with,
    as far as its table tells: episodes per checkpoint, whether checkpoints were evaluated;
    ``deterministic`` is unknown (None)."""
    import pandas as pd

    try:
        table = pd.read_parquet(path)
    except Exception:  # pyarrow raises its own error types for a damaged file
        return None
    checkpoint = table["checkpoint"] if "checkpoint" in table else pd.Series([None] * len(table))
    if checkpoint.isna().all():
        return {"episodes": len(table), "checkpoints": False, "deterministic": None}
    sizes = set(checkpoint.value_counts(dropna=False).tolist())
    episodes = sizes.pop() if len(sizes) == 1 else None
    return {"episodes": episodes, "checkpoints": True, "deterministic": None}


def eval_settings(run_dir: Path | str) -> dict[str, Any] | None:
    """What a run's :data:`EVAL_FILE` was made with: ``episodes``, ``deterministic`` and
    ``checkpoints`` (None: unknown), or None when there is no evaluation that reads back.

    They come from :data:`EVAL_SETTINGS_FILE` when it is there and agrees with the table's
    row count; an evaluation made before that file is judged by its table
    (:func:`_settings_from_table`).
    """
    run_dir = Path(run_dir)
    rows = _parquet_rows(run_dir / EVAL_FILE) if (run_dir / EVAL_FILE).is_file() else None
    if rows is None:
        return None
    try:
        stored = json.loads((run_dir / EVAL_SETTINGS_FILE).read_text(encoding="utf-8"))
    except FileNotFoundError:
        return _settings_from_table(run_dir / EVAL_FILE)
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    if not isinstance(stored, dict) or stored.get("rows") != rows:
        return None  # not the settings of this table
    return {k: stored.get(k) for k in ("episodes", "deterministic", "checkpoints")}


def eval_is_current(
    run_dir: Path | str,
    episodes: int,
    *,
    deterministic: bool | None = None,
    checkpoints: bool | None = None,
) -> bool:
    """True when the run's evaluation reads back and was made with ``episodes`` episodes,
    ``deterministic`` actions and ``checkpoints`` (None: either); a setting the
    evaluation did not record matches any."""
    found = eval_settings(run_dir)
    if found is None or found["episodes"] != episodes:
        return False
    wanted = {"deterministic": deterministic, "checkpoints": checkpoints}
    return all(v is None or found[k] is None or found[k] == v for k, v in wanted.items())
