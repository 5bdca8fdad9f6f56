"""Atomic file writes: results appear whole under their final name or not at all."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pandas as pd

from sadrl.errors import OutputError

__all__ = [
    "atomic_write_csv",
    "atomic_write_json",
    "atomic_write_parquet",
    "atomic_write_text",
    "building_folder",
    "check_destination",
    "read_json",
]


def _atomic(path: Path, write: Any, suffix: str = "") -> Path:
    """Call ``write(tmp_path)`` on a temporary file next to ``path``, then rename it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp" + suffix)
    os.close(fd)
    try:
        write(Path(tmp))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: Path | str, text: str) -> Path:
    """Write ``text`` to ``path`` atomically."""
    return _atomic(Path(path), lambda p: p.write_text(text, encoding="utf-8"))


def atomic_write_json(path: Path | str, data: Any) -> Path:
    """Write ``data`` as indented JSON to ``path`` atomically."""
    return atomic_write_text(path, json.dumps(data, indent=2, sort_keys=True, default=str) + "\n")


def atomic_write_parquet(path: Path | str, frame: pd.DataFrame) -> Path:
    """Write ``frame`` as Parquet to ``path`` atomically."""
    return _atomic(Path(path), lambda p: frame.to_parquet(p, index=False), suffix=".parquet")


def atomic_write_csv(path: Path | str, frame: pd.DataFrame) -> Path:
    """Write ``frame`` as CSV (no index) to ``path`` atomically."""
    return _atomic(Path(path), lambda p: frame.to_csv(p, index=False), suffix=".csv")


def read_json(path: Path | str) -> Any:
    """Read a JSON file."""
    return json.loads(Path(path).read_text(encoding="utf-8"))


def check_destination(out: Path) -> None:
    """Raise :class:`OutputError` if ``out`` exists and is anything but an empty folder."""
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise OutputError(f"{out} already exists and is not empty; refusing to overwrite it")


@contextmanager
def building_folder(out: Path | str) -> Iterator[Path]:
    """Yield a temporary folder next to ``out``; it becomes ``out`` when the block succeeds.

    A folder under its final name is therefore always complete. On failure the
    temporary folder is removed; temporaries left by a killed process are removed at
    the next build of the same folder. An existing non-empty ``out`` is never touched.
    """
    out = Path(out)
    check_destination(out)
    for stale in out.parent.glob(f".{out.name}.tmp-*"):
        shutil.rmtree(stale, ignore_errors=True)
    tmp = out.parent / f".{out.name}.tmp-{os.getpid()}"
    try:
        tmp.mkdir(parents=True)
    except OSError as err:
        raise OutputError(f"cannot write to {out.parent}: {err.strerror or err}") from None
    try:
        yield tmp
        check_destination(out)
        if out.exists():
            out.rmdir()
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
