"""Atomic writes and exclusive run claims: a run folder is built once, whole."""

from __future__ import annotations

import json
import multiprocessing
import os
import shutil
import socket
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

import sadrl.runtime.storage
from sadrl.errors import CorruptFileError, OutputError, RunClaimedError
from sadrl.runtime.storage import (
    STALE_AFTER_SECONDS,
    atomic_write_json,
    building_folder,
    check_destination,
    claim_owner,
    claimed,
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
    from sadrl.runtime.storage import claimed

    out = tmp_path / "eval.parquet"
    with claimed(out):
        assert claim_owner(out)["pid"] == os.getpid()
        # a second holder is refused while the first lives (here: this very process)
        with pytest.raises(RunClaimedError), claimed(out):
            pass
    assert claim_owner(out) is None


def _foreign_claim(path: Path, host: str, token: str, age: float = 0.0, pid: int = 1) -> None:
    """A claim written by a process on ``host``, its heartbeat ``age`` seconds old."""
    path.write_text(json.dumps({"host": host, "pid": pid, "token": token}))
    beat = time.time() - age
    os.utime(path, (beat, beat))


def test_claims_and_temporary_folders_carry_host_pid_and_token(tmp_path, monkeypatch):
    monkeypatch.setattr(socket, "gethostname", lambda: "node-a")
    out = tmp_path / "run"
    with building_folder(out) as tmp:
        owner = claim_owner(out)
        assert owner["host"] == "node-a" and owner["pid"] == os.getpid()
        assert len(owner["token"]) == 16 and owner["started"] <= owner["heartbeat"] + 1
        assert tmp.name == f".run.tmp-node-a-{os.getpid()}-{owner['token']}"
    assert claim_owner(out) is None


def test_a_local_claim_is_judged_by_its_pid_and_a_remote_one_by_its_heartbeat(monkeypatch):
    monkeypatch.setattr(socket, "gethostname", lambda: "node-a")
    now, dead, alive = time.time(), _dead_pid(), os.getpid()
    assert sadrl.runtime.storage._is_stale({"host": "node-a", "pid": dead}, now)  # at once
    assert not sadrl.runtime.storage._is_stale(
        {"host": "node-a", "pid": alive}, now - 10 * STALE_AFTER_SECONDS
    )
    # another host's pid means nothing here: only the heartbeat's age counts
    assert not sadrl.runtime.storage._is_stale(
        {"host": "node-b", "pid": dead}, now - STALE_AFTER_SECONDS + 5
    )
    assert sadrl.runtime.storage._is_stale(
        {"host": "node-b", "pid": alive}, now - STALE_AFTER_SECONDS - 5
    )


def test_another_hosts_claim_is_kept_while_fresh_and_taken_over_after_the_stale_age(
    tmp_path, monkeypatch
):
    out = tmp_path / "run"
    _foreign_claim(tmp_path / ".run.claim", "far-node", "f00d", pid=_dead_pid())
    theirs = tmp_path / ".run.tmp-far-node-7-f00d"
    theirs.mkdir()
    (theirs / "partial").write_text("theirs")
    real = time.time
    monkeypatch.setattr(time, "time", lambda: real() + STALE_AFTER_SECONDS - 5)
    with pytest.raises(RunClaimedError, match="far-node"), building_folder(out):
        pass
    assert (theirs / "partial").is_file() and claim_owner(out)["token"] == "f00d"
    # no heartbeat for longer than the stale age: the owner is gone, its run is rebuilt
    monkeypatch.setattr(time, "time", lambda: real() + STALE_AFTER_SECONDS + 5)
    with building_folder(out) as tmp:
        assert not theirs.exists() and claim_owner(out)["pid"] == os.getpid()
        (tmp / "x").write_text("1")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def _heartbeats() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name.startswith("sadrl-heartbeat")]


def test_the_heartbeat_refreshes_a_held_claim_and_stops_on_release(tmp_path, monkeypatch):
    monkeypatch.setattr(sadrl.runtime.storage, "HEARTBEAT_SECONDS", 0.02)
    out, claim = tmp_path / "run", tmp_path / ".run.claim"
    with claimed(out):
        assert len(_heartbeats()) == 1
        os.utime(claim, (1e9, 1e9))  # as if the last heartbeat were long ago
        deadline = time.monotonic() + 20
        while claim.stat().st_mtime == 1e9 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert claim.stat().st_mtime > time.time() - 60
    assert not _heartbeats() and not claim.exists()


def test_the_heartbeat_stops_when_the_claim_is_taken_over(tmp_path, monkeypatch):
    monkeypatch.setattr(sadrl.runtime.storage, "HEARTBEAT_SECONDS", 0.02)
    out = tmp_path / "run"
    with claimed(out):
        token = claim_owner(out)["token"]
        _foreign_claim(tmp_path / f".run.claim-after-{token}", "far-node", "beef")
        deadline = time.monotonic() + 20
        while _heartbeats() and time.monotonic() < deadline:
            time.sleep(0.01)
        assert not _heartbeats()
    assert claim_owner(out)["token"] == "beef"  # the new owner's claim is left alone


def _take_over(out: Path, barrier, results, done) -> None:
    barrier.wait()
    try:
        sadrl.runtime.storage._claim(out)
        results.put("won")
    except RunClaimedError:
        results.put("lost")
    done.wait(60)  # the winner holds its claim until every process has tried


@pytest.mark.parametrize("stale", ["dead pid on this host", "old heartbeat from another host"])
def test_concurrent_take_overs_of_one_stale_claim_have_exactly_one_winner(tmp_path, stale):
    ctx = multiprocessing.get_context("fork")
    for attempt in range(3):
        out, claim = tmp_path / f"run{attempt}", tmp_path / f".run{attempt}.claim"
        if stale.startswith("dead"):
            _foreign_claim(claim, socket.gethostname(), "dead", pid=_dead_pid())
        else:
            _foreign_claim(claim, "far-node", "dead", age=STALE_AFTER_SECONDS + 60)
        barrier, results, done = ctx.Barrier(4), ctx.Queue(), ctx.Event()
        procs = [ctx.Process(target=_take_over, args=(out, barrier, results, done)) for _ in "abcd"]
        for proc in procs:
            proc.start()
        try:
            outcomes = sorted(results.get(timeout=120) for _ in procs)
        finally:
            done.set()
            for proc in procs:
                proc.join(60)
        assert outcomes == ["lost", "lost", "lost", "won"]
        owner = claim_owner(out)
        assert owner["token"] != "dead" and owner["pid"] in {p.pid for p in procs}


@pytest.mark.parametrize("first", ["still holds it", "has released it"])
def test_a_slow_take_over_of_a_claim_another_process_took_first_is_safe(
    tmp_path, monkeypatch, first
):
    out = tmp_path / "run"
    _foreign_claim(tmp_path / ".run.claim", "far-node", "dead", age=STALE_AFTER_SECONDS + 60)
    publish, others = sadrl.runtime.storage._publish, []

    def slow_publish(out_: Path, target: Path, me: dict) -> bool:
        # between reading the stale claim and creating its successor, another process
        # (here: another claim of this process) takes it over
        monkeypatch.setattr(sadrl.runtime.storage, "_publish", publish)
        others.append(sadrl.runtime.storage._claim(out_))
        if first == "has released it":
            others.pop().release()
        return publish(out_, target, me)

    monkeypatch.setattr(sadrl.runtime.storage, "_publish", slow_publish)
    if first == "still holds it":
        with pytest.raises(RunClaimedError, match="being built"):
            sadrl.runtime.storage._claim(out)
        assert claim_owner(out)["token"] == others[0].me["token"]
        others[0].release()
    else:  # its late successor is unreachable, withdrawn, and a fresh claim taken
        holder = sadrl.runtime.storage._claim(out)
        assert [p.name for p in tmp_path.iterdir()] == [".run.claim"]
        assert claim_owner(out)["token"] == holder.me["token"]
        holder.release()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("body", ["fails", "succeeds"])
def test_an_owner_whose_claim_was_taken_over_discards_its_work(tmp_path, body):
    out = tmp_path / "run"
    with pytest.raises(RunClaimedError, match="taken over"), building_folder(out) as tmp:
        (tmp / "x").write_text("1")
        token = claim_owner(out)["token"]
        # we stalled past the stale age: another host took over and removed our folder
        _foreign_claim(tmp_path / f".run.claim-after-{token}", "far-node", "beef")
        shutil.rmtree(tmp)
        if body == "fails":
            (tmp / "y").write_text("2")
    assert not out.exists() and not tmp.exists()
    assert claim_owner(out)["token"] == "beef"


@pytest.mark.parametrize("when", ["before the last check", "during the rename"])
def test_a_folder_finished_elsewhere_during_the_build_is_an_output_error(
    tmp_path, monkeypatch, when
):
    out = tmp_path / "run"
    replace = os.replace

    def finish_elsewhere() -> None:
        out.mkdir()
        (out / "x").write_text("theirs")

    def racing_replace(src, dst) -> None:
        if Path(dst) == out:
            finish_elsewhere()
        replace(src, dst)

    if when == "during the rename":
        monkeypatch.setattr(os, "replace", racing_replace)
    with pytest.raises(OutputError, match="already exists"), building_folder(out) as tmp:
        (tmp / "x").write_text("mine")
        if when == "before the last check":
            finish_elsewhere()
    assert (out / "x").read_text() == "theirs"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]
