"""Provenance of a run: which code, which libraries, which machine and command made it.

A run folder's name hashes its config, not the code; ``provenance.json`` says the rest,
so a reused folder can be told apart from one the current code would make: a sweep that
reuses finished runs made by another sadrl version or git commit says so
(:class:`ProvenanceWarning`), or refuses them under :func:`provenance_policy` (strict).
"""

from __future__ import annotations

import json
import platform
import shlex
import socket
import subprocess
import sys
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any

from sadrl.errors import ConfigMismatchError

__all__ = [
    "LIBRARIES",
    "PROVENANCE_FILE",
    "ProvenanceMismatchError",
    "ProvenanceWarning",
    "check_provenance",
    "code_identity",
    "git_state",
    "other_code",
    "provenance",
    "provenance_policy",
    "strict_default",
    "utc_now",
]

#: how a run was made: code version and commit, libraries, host, times, command
PROVENANCE_FILE = "provenance.json"
#: what tells two runs' code apart (the rest of the record says where and when)
CODE_FIELDS: tuple[str, ...] = ("sadrl_version", "git_commit")


class ProvenanceWarning(UserWarning):
    """Finished runs made by another sadrl version or git commit are reused."""


class ProvenanceMismatchError(ConfigMismatchError):
    """Under strict provenance, finished runs made by other code are refused."""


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


def code_identity() -> dict[str, Any]:
    """The running code: ``sadrl_version``, ``git_commit`` and ``git_dirty`` (None
    outside a git checkout)."""
    git = git_state()
    return {
        "sadrl_version": _version("sadrl"),
        "git_commit": None if git is None else git["commit"],
        "git_dirty": None if git is None else git["dirty"],
    }


def provenance(start: str, end: str, argv: list[str] | None = None) -> dict[str, Any]:
    """The record written to a run folder's ``provenance.json``."""
    return {
        **code_identity(),
        "python": platform.python_version(),
        "libraries": {name: _version(name) for name in LIBRARIES},
        "host": socket.gethostname(),
        "start": start,
        "end": end,
        "command": shlex.join(sys.argv if argv is None else argv),
    }


_STRICT: ContextVar[bool] = ContextVar("sadrl_strict_provenance", default=False)


@contextmanager
def provenance_policy(strict: bool) -> Iterator[None]:
    """Within the block, sweeps that pass no ``strict_provenance`` of their own refuse
    (``strict``) or only warn about finished runs made by other code: how
    ``reproduce(strict_provenance=True)`` reaches the sweeps of its experiment."""
    token = _STRICT.set(bool(strict))
    try:
        yield
    finally:
        _STRICT.reset(token)


def strict_default() -> bool:
    """Whether sweeps refuse runs made by other code unless told (:func:`provenance_policy`)."""
    return _STRICT.get()


def _describe(record: dict[str, Any]) -> str:
    commit = record.get("git_commit")
    where = f"commit {str(commit)[:12]}" if commit else "no git commit"
    return f"sadrl {record.get('sadrl_version') or '?'} at {where}"


def other_code(run_dir: Path | str, current: dict[str, Any]) -> str | None:
    """How the code that made ``run_dir`` differs from ``current`` (a
    :func:`code_identity`), e.g. ``"sadrl 0.3.0 at commit 1a2b3c4d5e6f"``, or None when
    it is the same; a run without a readable ``provenance.json`` (made before runs
    recorded it) is other code."""
    try:
        record = json.loads((Path(run_dir) / PROVENANCE_FILE).read_text(encoding="utf-8"))
    except FileNotFoundError:
        return f"no {PROVENANCE_FILE} (made before runs recorded their code)"
    except (OSError, UnicodeDecodeError, ValueError):
        return f"an unreadable {PROVENANCE_FILE}"
    if not isinstance(record, dict):
        return f"an unreadable {PROVENANCE_FILE}"
    if all(record.get(k) == current.get(k) for k in CODE_FIELDS):
        return None
    return _describe(record)


def check_provenance(run_dirs: Sequence[Path], *, strict: bool) -> None:
    """Warn in one line (:class:`ProvenanceWarning`) when finished runs about to be reused
    were made by other code than this process runs; with ``strict``, refuse them
    (:class:`ProvenanceMismatchError`) instead."""
    if not run_dirs:
        return
    current = code_identity()
    others = [(p, why) for p in run_dirs if (why := other_code(p, current)) is not None]
    if not others:
        return
    first, why = others[0]
    where = Path(first).parent
    text = (
        f"{len(others)} finished run(s) under {where} were made by other code than this "
        f"{_describe(current)} (e.g. {Path(first).name}: {why})"
    )
    if strict:
        raise ProvenanceMismatchError(
            f"{text}; use another output folder, or leave out strict provenance to reuse them"
        )
    warnings.warn(
        f"{text}; reusing them (strict provenance refuses)", ProvenanceWarning, stacklevel=3
    )
