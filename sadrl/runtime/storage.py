"""Atomic file writes and exclusive run claims, safe on a file system many hosts share.

Results appear whole under their final name or not at all: a file is written under a
temporary name and renamed; a run folder is built in a temporary folder
``.NAME.tmp-HOST-PID-TOKEN`` beside it and renamed into place (:func:`building_folder`).

**Claims.** Building ``NAME`` (or evaluating it, :func:`claimed`) takes its exclusive
claim: a file ``.NAME.claim`` holding the owner's JSON ``{"host", "pid", "token",
"started"}`` (``socket.gethostname()``, process id, a random token, the claim's start
time). It is written to a private file and hard-linked into place, so it appears whole
and, of two processes creating it at once, exactly one succeeds. While it holds the
claim, the owner's daemon thread touches the claim file every :data:`HEARTBEAT_SECONDS`:
the file's modification time is the heartbeat. A claim is *stale* when

* its owner ran on this host and its pid is dead (known at once), or
* its owner ran on another host (whose pids cannot be checked here) and its heartbeat
  is older than :data:`STALE_AFTER_SECONDS`; an unreadable claim is judged the same way.

A live claim is respected: :class:`RunClaimedError`, nothing touched, its owner's
temporary folder kept. A stale claim is taken over by creating, in the same exclusive
way, its successor ``.NAME.claim-after-TOKEN`` (TOKEN: the stale owner's). The owner is
the last of the chain ``.NAME.claim`` → its successor → ..., so of several processes
taking over one stale claim exactly one wins, and take-over removes nothing another
process may be reading. Releasing removes the whole chain, base first.

**Restarts.** A run's new owner removes every temporary folder of that run (only a
claim's holder builds, so they are dead owners') and builds it from scratch: a run
killed part-way (a wall-time limit, a crash, a lost node) restarts from the beginning on
the next sweep once its claim is stale -- at once on the same host, after
:data:`STALE_AFTER_SECONDS` from another. An owner that finds its claim taken over (it
stalled for longer than that) discards its work with a :class:`RunClaimedError`.

Assumptions: host names are unique among the hosts sharing the folder, their clocks
agree with the file server's to well within :data:`STALE_AFTER_SECONDS`, and the file
system creates names atomically (``link``, or ``O_EXCL`` without hard links), as local
file systems and NFS v3+ do.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import random
import re
import secrets
import shutil
import socket
import tempfile
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from sadrl.errors import CorruptFileError, OutputError, RunClaimedError

__all__ = [
    "HEARTBEAT_SECONDS",
    "STALE_AFTER_SECONDS",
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

#: Seconds between two heartbeats (touches of the claim file) of a claim's owner.
HEARTBEAT_SECONDS: float = 30.0
#: Age in seconds (10 minutes, 20 missed heartbeats) past which the heartbeat of a claim
#: from another host is stale and the claim may be taken over.
STALE_AFTER_SECONDS: float = 600.0

_TOKEN = re.compile(r"[A-Za-z0-9_-]{1,64}")  # safe in a file name
_MAX_CHAIN = 10_000  # take-overs of one claim before it is released: a guard, not a limit
_ATTEMPTS = 50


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


def _successor_path(out: Path, token: str) -> Path:
    return out.parent / f".{out.name}.claim-after-{token}"


def _host() -> str:
    return socket.gethostname()


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, owned by another user
        return True
    return True


@dataclass(frozen=True)
class _Link:
    """One file of a claim chain: where it is, whom it names, its heartbeat (mtime)."""

    path: Path
    owner: dict[str, Any]
    heartbeat: float


def _read_link(path: Path) -> _Link | None:
    """The claim file at ``path``, or None when there is none.

    An unreadable one (its owner was killed while writing it without hard links, or it
    is damaged) names nobody: host ``""``, pid 0, so it is stale once its age exceeds
    :data:`STALE_AFTER_SECONDS`.
    """
    try:
        with open(path, "rb") as handle:  # one open: heartbeat and content of the same file
            info = os.fstat(handle.fileno())
            data = handle.read()
    except FileNotFoundError:
        return None
    except OSError as err:
        raise OutputError(f"cannot read {path}: {err.strerror or err}") from None
    try:
        owner = json.loads(data.decode("utf-8"))
    except ValueError:  # empty, truncated, not UTF-8 or not JSON
        owner = None
    if not isinstance(owner, dict) or not _TOKEN.fullmatch(str(owner.get("token", ""))):
        owner = {"host": "", "pid": 0, "token": f"unreadable{info.st_ino:x}"}
    return _Link(path, owner, info.st_mtime)


def _chain(out: Path) -> list[_Link]:
    """The claim chain of ``out``: ``.NAME.claim``, then each successor; the last owns."""
    links: list[_Link] = []
    path = _claim_path(out)
    while len(links) < _MAX_CHAIN and (link := _read_link(path)) is not None:
        links.append(link)
        path = _successor_path(out, str(link.owner["token"]))
    return links


def claim_owner(out: Path | str) -> dict[str, Any] | None:
    """The owner of the claim on ``out`` (host, pid, token, started, and ``heartbeat``: the
    claim file's modification time), or None when unclaimed."""
    chain = _chain(Path(out))
    if not chain:
        return None
    return {**chain[-1].owner, "heartbeat": chain[-1].heartbeat}


def _is_stale(owner: dict[str, Any], heartbeat: float) -> bool:
    """Whether a claim may be taken over (rules in the module docstring): an owner on this
    host is judged by its pid, one on another host by the age of its heartbeat."""
    if owner.get("host") == _host():
        try:
            pid = int(owner.get("pid", 0))
        except (TypeError, ValueError):
            pid = 0
        return pid <= 0 or not _pid_alive(pid)
    return time.time() - heartbeat > STALE_AFTER_SECONDS


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _publish(out: Path, target: Path, me: dict[str, Any]) -> bool:
    """Create ``target`` holding ``me``, whole, unless it exists (then False).

    The claim is written to a private file and hard-linked to ``target``: ``link`` fails
    atomically when the name exists (over NFS too), so of two creators exactly one wins
    and nobody reads a half-written claim. Without hard links, ``O_EXCL`` does the same.
    """
    new = out.parent / f".{out.name}.claim-new-{me['token']}"
    text = json.dumps(me)
    try:
        new.write_text(text, encoding="utf-8")
        try:
            os.link(new, target)
        except FileExistsError:
            return _same_file(new, target)  # NFS may answer a retried link that succeeded
        except OSError as err:
            if err.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.ENOTSUP, errno.ENOSYS):
                raise
            try:
                fd = os.open(target, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                return False
            with os.fdopen(fd, "w", encoding="utf-8") as handle:
                handle.write(text)
        return True
    except OSError as err:
        raise OutputError(f"cannot write to {out.parent}: {err.strerror or err}") from None
    finally:
        with contextlib.suppress(OSError):
            new.unlink(missing_ok=True)


def _remove_garbage(out: Path, chain: list[_Link]) -> None:
    """Remove claim files of ``out`` outside its chain and older than the stale age: left
    by a process killed while releasing or while publishing its claim."""
    keep = {link.path.name for link in chain}
    now = time.time()
    for pattern in (f".{out.name}.claim-after-*", f".{out.name}.claim-new-*"):
        for path in out.parent.glob(pattern):
            with contextlib.suppress(OSError):
                if path.name not in keep and now - path.stat().st_mtime > STALE_AFTER_SECONDS:
                    path.unlink()


class _Holder:
    """A claim this process holds: its file in the chain, and the heartbeat thread that
    touches that file every :data:`HEARTBEAT_SECONDS` until :meth:`release`."""

    def __init__(self, out: Path, me: dict[str, Any], path: Path) -> None:
        self.out, self.me, self.path = out, me, path
        self._stop = threading.Event()
        self._thread = threading.Thread(
            target=self._beat, name=f"sadrl-heartbeat {path.name}", daemon=True
        )
        self._thread.start()

    def held(self) -> bool:
        """True while this claim is the last of the chain (not taken over, not released)."""
        chain = _chain(self.out)
        return bool(chain) and chain[-1].path == self.path and self._mine(chain[-1])

    def _mine(self, link: _Link) -> bool:
        return link.owner.get("token") == self.me["token"]

    def _beat(self) -> None:
        while not self._stop.wait(HEARTBEAT_SECONDS):
            try:
                if not self.held():
                    return  # taken over: nothing of ours to refresh
                os.utime(self.path)
            except OSError:  # the shared file system hiccuped: try at the next beat
                continue

    def release(self) -> None:
        """Stop the heartbeat and remove the chain, if this claim still owns it.

        The base goes first: a process that took over a link of this chain meanwhile
        then finds its successor unreachable from the base and withdraws it.
        """
        self._stop.set()
        self._thread.join()
        chain = _chain(self.out)
        if chain and chain[-1].path == self.path and self._mine(chain[-1]):
            for link in chain:
                with contextlib.suppress(OSError):
                    link.path.unlink(missing_ok=True)


def _busy(out: Path, link: _Link) -> str:
    owner = link.owner
    age = max(0.0, time.time() - link.heartbeat)
    return (
        f"{out} is being built by another process (pid {owner.get('pid')} on "
        f"{owner.get('host') or 'an unknown host'}, heartbeat {age:.0f} s ago)"
    )


def _claim(out: Path) -> _Holder:
    """Take ``out``'s claim, fresh or over a stale one; a :class:`RunClaimedError` if live.

    Each attempt reads the chain, then creates the base (no chain) or the stale tail's
    successor exclusively, then checks that the chain from the base now ends with it (a
    link made after the chain was released is unreachable: withdrawn, and tried again).
    """
    me = {
        "host": _host(),
        "pid": os.getpid(),
        "token": secrets.token_hex(8),
        "started": time.time(),
    }
    for _ in range(_ATTEMPTS):
        chain = _chain(out)
        if not chain:
            target = _claim_path(out)
        elif _is_stale(chain[-1].owner, chain[-1].heartbeat):
            target = _successor_path(out, str(chain[-1].owner["token"]))
        else:
            raise RunClaimedError(_busy(out, chain[-1]))
        if _publish(out, target, me):
            now = _chain(out)
            if now and now[-1].path == target and now[-1].owner.get("token") == me["token"]:
                _remove_garbage(out, now)
                return _Holder(out, me, target)
            link = _read_link(target)  # unreachable: withdraw it
            if link is not None and link.owner.get("token") == me["token"]:
                with contextlib.suppress(OSError):
                    target.unlink()
        time.sleep(random.uniform(0.0, 0.02))  # another process moved first: look again
    raise RunClaimedError(f"{out} is contended by other processes; try again")


@contextmanager
def claimed(out: Path | str) -> Iterator[None]:
    """Hold ``out``'s exclusive claim for the block (a :class:`RunClaimedError` when a live
    process holds it), e.g. while one process evaluates a finished run."""
    holder = _claim(Path(out))
    try:
        yield
    finally:
        holder.release()


def _lost(out: Path) -> RunClaimedError:
    return RunClaimedError(
        f"{out}: this process stalled past the stale age and its claim was taken over; "
        "its work is discarded (another process builds the run)"
    )


def _remove_temporaries(out: Path) -> None:
    """Remove every temporary folder of ``out``: its claim's holder (the caller) is the only
    process that builds it, so they are dead owners' (killed part-way)."""
    for stale in out.parent.glob(f".{out.name}.tmp-*"):
        if stale.is_dir() and not stale.is_symlink():
            shutil.rmtree(stale, ignore_errors=True)


def _move_into_place(tmp: Path, out: Path) -> None:
    """Rename the finished ``tmp`` to ``out`` (absent or an empty folder); an
    :class:`OutputError` when another process finished ``out`` first."""
    try:
        if out.is_dir() and not out.is_symlink():
            with contextlib.suppress(FileNotFoundError):
                out.rmdir()
        os.replace(tmp, out)
    except OSError as err:
        check_destination(out)  # raises when another process finished out meanwhile
        raise OutputError(f"cannot move {tmp} to {out}: {err.strerror or err}") from None


@contextmanager
def building_folder(out: Path | str) -> Iterator[Path]:
    """Yield a temporary folder next to ``out``; it becomes ``out`` when the block succeeds.

    The build holds ``out``'s claim (module docstring): while a live owner holds it,
    another process gets a :class:`RunClaimedError` and touches nothing. The new owner of
    a stale claim removes the dead owners' temporary folders and builds from scratch; an
    owner whose claim was taken over gets a :class:`RunClaimedError` at the end. A folder
    under its final name is therefore complete and built once. An existing non-empty
    ``out`` is never touched (an :class:`OutputError`, also when it appears meanwhile).
    """
    out = Path(out)
    check_destination(out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(f"cannot write to {out.parent}: {err.strerror or err}") from None
    holder = _claim(out)
    try:
        check_destination(out)  # finished by another process while we waited for the claim
        _remove_temporaries(out)
        host = re.sub(r"[^A-Za-z0-9._-]", "_", holder.me["host"]) or "_"
        tmp = out.parent / f".{out.name}.tmp-{host}-{holder.me['pid']}-{holder.me['token']}"
        try:
            tmp.mkdir()
        except OSError as err:
            raise OutputError(f"cannot write to {out.parent}: {err.strerror or err}") from None
        try:
            try:
                yield tmp
            except Exception as err:
                if not holder.held():  # e.g. our folder removed by the process that took over
                    raise _lost(out) from err
                raise
            if not holder.held():
                raise _lost(out)
            check_destination(out)
            _move_into_place(tmp, out)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
    finally:
        holder.release()
