"""Provenance of a run: which code, which libraries, which machine and command made it.

A run folder's name hashes its config, not the code; ``provenance.json`` says the rest,
so a reused folder can be told apart from one the current code would make.
"""

from __future__ import annotations

import platform
import shlex
import socket
import subprocess
import sys
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any

__all__ = ["LIBRARIES", "git_state", "provenance", "utc_now"]

#: The distributions whose versions a run records.
LIBRARIES: tuple[str, ...] = (
    "sadrl",
    "torch",
    "stable-baselines3",
    "scikit-learn",
    "numpy",
    "gymnasium",
    "pandas",
)


def utc_now() -> str:
    """The current time in UTC, ISO 8601 to the second."""
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def git_state(path: Path | None = None) -> dict[str, Any] | None:
    """``{"commit", "dirty"}`` of the git checkout holding ``path`` (default: this
    package), or None when it is not in a checkout (e.g. an installed wheel) or git is
    missing."""
    where = Path(path) if path is not None else Path(__file__).resolve().parent

    def git(*args: str) -> str:
        done = subprocess.run(
            ["git", "-C", str(where), *args], capture_output=True, text=True, timeout=10
        )
        if done.returncode != 0:
            raise OSError(done.stderr.strip())
        return done.stdout.strip()

    try:
        commit = git("rev-parse", "HEAD")
        dirty = bool(git("status", "--porcelain", "--untracked-files=no"))
    except (OSError, subprocess.SubprocessError):
        return None
    return {"commit": commit, "dirty": dirty}


def provenance(start: str, end: str, argv: list[str] | None = None) -> dict[str, Any]:
    """The record written to a run folder's ``provenance.json``."""
    git = git_state()
    return {
        "sadrl_version": _version("sadrl"),
        "git_commit": None if git is None else git["commit"],
        "git_dirty": None if git is None else git["dirty"],
        "python": platform.python_version(),
        "libraries": {name: _version(name) for name in LIBRARIES},
        "host": socket.gethostname(),
        "start": start,
        "end": end,
        "command": shlex.join(sys.argv if argv is None else argv),
    }
