"""Atomic file writes: results appear whole under their final name or not at all."""

from __future__ import annotations

import json
import os
import secrets
import shutil
import socket
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pandas as pd

from sadrl.errors import CorruptFileError, OutputError, RunClaimedError

__all__ = [
    "atomic_write_csv",
    "atomic_write_json",
    "atomic_write_parquet",
    "atomic_write_text",
    "building_folder",
    "check_destination",
    "claim_owner",
    "claimed",
    "read_json",
    "read_parquet",
]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _atomic(path: Path, write: Any, suffix: str = "") -> Path:
    """Call ``write(tmp_path)`` on a temporary file next to ``path``, then rename it.

    The file gets the permissions of a normally created file (0666 less the umask),
    not the 0600 of a temporary file.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp" + suffix)
    os.close(fd)
    try:
        write(Path(tmp))
        os.chmod(tmp, 0o666 & ~_umask())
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


def atomic_write_pickle(path: Path | str, data: Any) -> Path:
    """Pickle ``data`` to ``path`` atomically (for state that JSON cannot hold, e.g.
    arrays and generator states)."""
    import pickle

    return _atomic(Path(path), lambda p: p.write_bytes(pickle.dumps(data)))


def read_json(path: Path | str) -> Any:
    """Read a JSON file; an empty, truncated or unreadable one is a :class:`CorruptFileError`."""
    path = Path(path)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CorruptFileError(f"{path} is missing") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise CorruptFileError(f"{path} is empty, truncated or not JSON ({err})") from None


def read_parquet(path: Path | str) -> pd.DataFrame:
    """Read a Parquet table; a damaged or empty one is a :class:`CorruptFileError`."""
    path = Path(path)
    try:
        return pd.read_parquet(path)
    except FileNotFoundError:
        raise CorruptFileError(f"{path} is missing") from None
    except Exception as err:  # pyarrow raises its own error types for a damaged file
        raise CorruptFileError(f"{path} is empty, truncated or not Parquet ({err})") from None


def check_destination(out: Path) -> None:
    """Raise :class:`OutputError` if ``out`` exists and is anything but an empty folder
    (a dangling symlink included: the result could not be renamed onto it)."""
    out = Path(out)
    if out.is_symlink() and not out.exists():
        raise OutputError(f"{out} is a dangling symbolic link; refusing to write through it")
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise OutputError(f"{out} already exists and is not empty; refusing to overwrite it")


def _claim_path(out: Path) -> Path:
    return out.parent / f".{out.name}.claim"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, owned by another user
        return True
    return True


def claim_owner(out: Path | str) -> dict[str, Any] | None:
    """The owner (host, pid, token) of the claim on ``out``, or None when unclaimed.

    A claim that cannot be read (its owner was killed while writing it) reads as an
    owner with pid 0, i.e. dead.
    """
    path = _claim_path(Path(out))
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None
    except (OSError, ValueError):
        return {"host": socket.gethostname(), "pid": 0, "token": ""}


def _is_stale(owner: dict[str, Any]) -> bool:
    """A claim is stale when its owner ran on this host and is no longer alive.

    A claim from another host is never taken over here (no heartbeat to judge it by).
    """
    if owner.get("host") != socket.gethostname():
        return False
    pid = int(owner.get("pid", 0))
    return pid <= 0 or not _pid_alive(pid)


def _claim(out: Path) -> dict[str, Any]:
    """Create ``out``'s claim file exclusively, taking over a stale one; else raise."""
    path = _claim_path(out)
    me = {"host": socket.gethostname(), "pid": os.getpid(), "token": secrets.token_hex(4)}
    for _ in range(3):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            owner = claim_owner(out)
            if owner is None:
                continue  # released meanwhile: try again
            if not _is_stale(owner):
                raise RunClaimedError(
                    f"{out} is being built by another process (pid {owner.get('pid')} on "
                    f"{owner.get('host')})"
                ) from None
            # the owner died: remove its temporary folder and the claim, then retry
            for stale in out.parent.glob(f".{out.name}.tmp-{owner.get('pid')}-*"):
                shutil.rmtree(stale, ignore_errors=True)
            path.unlink(missing_ok=True)
            continue
        except OSError as err:
            raise OutputError(f"cannot write to {out.parent}: {err.strerror or err}") from None
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            json.dump(me, handle)
        return me
    raise RunClaimedError(f"{out} is contended by other processes; try again")


def _release(out: Path, me: dict[str, Any]) -> None:
    if claim_owner(out) == me:
        _claim_path(out).unlink(missing_ok=True)


@contextmanager
def claimed(out: Path | str) -> Iterator[None]:
    """Hold ``out``'s exclusive claim for the block (a :class:`RunClaimedError` when a live
    process holds it), e.g. while one process evaluates a finished run."""
    out = Path(out)
    me = _claim(out)
    try:
        yield
    finally:
        _release(out, me)


@contextmanager
def building_folder(out: Path | str) -> Iterator[Path]:
    """Yield a temporary folder next to ``out``; it becomes ``out`` when the block succeeds.

    The build is claimed exclusively (``.NAME.claim``, created with ``O_EXCL``, holding
    host, pid and a random token): while its owner lives, another process gets a
    :class:`RunClaimedError` and touches nothing. A claim whose owner died (same host) is
    taken over and the dead owner's temporary folder removed. A folder under its final
    name is therefore always complete and built once. An existing non-empty ``out`` is
    never touched.
    """
    out = Path(out)
    check_destination(out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(f"cannot write to {out.parent}: {err.strerror or err}") from None
    me = _claim(out)
    try:
        check_destination(out)  # finished by another process while we waited for the claim
        tmp = out.parent / f".{out.name}.tmp-{me['pid']}-{me['token']}"
        try:
            tmp.mkdir()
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
    finally:
        _release(out, me)
