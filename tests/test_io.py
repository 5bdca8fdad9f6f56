"""Atomic writes and exclusive run claims: a run folder is built once, whole."""

from __future__ import annotations

import json
import os
import socket
import stat
import subprocess
import sys

import pytest

from sadrl.errors import CorruptFileError, OutputError, RunClaimedError
from sadrl.io import (
    atomic_write_json,
    building_folder,
    check_destination,
    claim_owner,
    read_json,
    read_parquet,
)


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_a_live_claim_is_respected_and_its_temporary_folder_kept(tmp_path):
    out = tmp_path / "run"
    with building_folder(out) as tmp:
        (tmp / "partial.txt").write_text("mine")
        owner = claim_owner(out)
        assert owner["pid"] == os.getpid() and owner["host"] == socket.gethostname()
        # a second builder (here: the same live process) is refused and touches nothing
        with (
            pytest.raises(RunClaimedError, match="being built by another process"),
            building_folder(out),
        ):
            pass
        assert (tmp / "partial.txt").read_text() == "mine"
        assert not out.exists()
    assert (out / "partial.txt").is_file() and claim_owner(out) is None


def test_a_dead_owners_claim_is_taken_over_and_its_temporary_folder_removed(tmp_path):
    out = tmp_path / "run"
    pid = _dead_pid()
    claim = tmp_path / ".run.claim"
    claim.write_text(json.dumps({"host": socket.gethostname(), "pid": pid, "token": "ab"}))
    stale = tmp_path / f".run.tmp-{pid}-ab"
    stale.mkdir()
    with building_folder(out) as tmp:
        assert not stale.exists()
        (tmp / "x").write_text("1")
    assert (out / "x").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_a_claim_from_another_host_is_kept(tmp_path):
    out = tmp_path / "run"
    (tmp_path / ".run.claim").write_text(json.dumps({"host": "elsewhere", "pid": 1, "token": "z"}))
    with pytest.raises(RunClaimedError, match="elsewhere"), building_folder(out):
        pass


def test_a_failed_build_leaves_nothing_and_releases_the_claim(tmp_path):
    out = tmp_path / "run"
    with pytest.raises(RuntimeError), building_folder(out):
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_dangling_symlink_is_refused(tmp_path):
    link = tmp_path / "out"
    link.symlink_to(tmp_path / "missing" / "target")
    with pytest.raises(OutputError, match="dangling"):
        check_destination(link)


def test_results_get_the_users_umask_not_0600(tmp_path):
    old = os.umask(0o022)
    try:
        path = atomic_write_json(tmp_path / "a.json", {"x": 1})
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644


@pytest.mark.parametrize("content", [b"", b"{ not json", b"\xff\xfe"])
def test_damaged_json_and_parquet_are_named_errors(tmp_path, content):
    (tmp_path / "c.json").write_bytes(content)
    (tmp_path / "e.parquet").write_bytes(content)
    with pytest.raises(CorruptFileError):
        read_json(tmp_path / "c.json")
    with pytest.raises(CorruptFileError):
        read_parquet(tmp_path / "e.parquet")


def test_claimed_holds_the_claim_for_its_block_only(tmp_path):
    from sadrl.io import claimed

    out = tmp_path / "eval.parquet"
    with claimed(out):
        assert claim_owner(out)["pid"] == os.getpid()
        # a second holder is refused while the first lives (here: this very process)
        with pytest.raises(RunClaimedError), claimed(out):
            pass
    assert claim_owner(out) is None
