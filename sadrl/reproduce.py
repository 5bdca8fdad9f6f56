"""reproduce(): sweep → evaluation → analysis → report for one of the paper's domains.

The output folder remembers its preset and the wall time of every invocation (killed
ones included) in ``reproduce.json``; started again, it resumes the sweep and reports
the total time.
"""

from __future__ import annotations

import os
import shlex
import sys
import threading
import time
from pathlib import Path
from typing import Any

from sadrl.errors import (
    ConfigMismatchError,
    CorruptFileError,
    OutputError,
    SadrlError,
    UnknownNameError,
)
from sadrl.experiments.base import Experiment
from sadrl.runtime.executors import Executor, make_executor
from sadrl.runtime.provenance import code_identity, provenance_policy
from sadrl.runtime.storage import atomic_write_json, atomic_write_text, read_json

__all__ = [
    "DEPRECATED",
    "EXPERIMENTS",
    "canonical",
    "experiment",
    "incomplete_note",
    "mark_incomplete",
    "missing_runs",
    "report_folder",
    "reproduce",
    "reproduce_part",
]

#: experiment name -> module path (a module whose ``EXPERIMENT`` is an
#: :class:`~sadrl.experiments.base.Experiment`)
EXPERIMENTS: dict[str, str] = {
    "agw": "sadrl.experiments.agw",
    "sam": "sadrl.experiments.sam",
    "opponents": "sadrl.experiments.opponents",
    "collapse": "sadrl.experiments.collapse",
    "memory": "sadrl.experiments.memory",
    "decoys": "sadrl.experiments.decoys",
    "methods": "sadrl.experiments.methods",
    "all": "sadrl.experiments.all",
}
#: Old experiment names, kept for one release (``sadrl reproduce`` says so in one line):
#: old name -> new name. Folders made under an old name resume under the new one.
DEPRECATED: dict[str, str] = {
    "adversaries": "opponents",
    "agw-variants": "collapse",
    "beyond": "memory",
}


def canonical(name: str) -> str:
    """The experiment's current name (an old name of :data:`DEPRECATED` mapped to it)."""
    return DEPRECATED.get(name, name)


def experiment(name: str) -> Experiment:
    """The experiment called ``name`` (or by an old name of :data:`DEPRECATED`)."""
    import importlib

    name = canonical(name)
    if name not in EXPERIMENTS:
        raise UnknownNameError(
            f"unknown experiment {name!r}; choose one of {', '.join(EXPERIMENTS)}"
        )
    return importlib.import_module(EXPERIMENTS[name]).EXPERIMENT


def missing_runs(exp: Experiment, out: Path, preset: Any) -> list[str]:
    """The runs (or agent evaluations) of ``preset`` that ``out`` lacks, by name."""
    return list(exp.missing(out, preset))


def incomplete_note(missing: list[str]) -> str:
    """The line at the top of a report written over an incomplete run set
    (``sadrl report --allow-incomplete``): how many runs are missing and which."""
    shown = ", ".join(missing[:5]) + (f" and {len(missing) - 5} more" if len(missing) > 5 else "")
    return (
        f"> **Incomplete run set**: {len(missing)} run(s) of the preset are missing or unevaluated "
        f"({shown}); this report was written with `--allow-incomplete`, and its numbers "
        "cover only the runs present."
    )


def mark_incomplete(report: Path, missing: list[str]) -> Path:
    """Put :func:`incomplete_note` at the top of the freshly written ``report``; nothing
    to do when nothing is missing. Every experiment's report gets it this way, whatever
    its ``write_report`` does."""
    if not missing:
        return report
    return atomic_write_text(
        report, incomplete_note(missing) + "\n\n" + report.read_text(encoding="utf-8")
    )


def report_folder(out: Path, *, allow_incomplete: bool = False) -> tuple[Path, list[str]]:
    """Rewrite the report of the reproduction folder ``out`` (``sadrl report``): the
    report's path and the runs it lacks. An incomplete folder is refused unless
    ``allow_incomplete``, and then its report says so at its top (:func:`mark_incomplete`).
    The wall time stays that of the reproduce invocations: rewriting is not one."""
    meta_path = out / "reproduce.json"
    if not meta_path.is_file():
        raise SadrlError(f"{out} is not a reproduction folder (no reproduce.json)")
    meta = read_json(meta_path)
    if not isinstance(meta, dict) or not {"experiment", "preset", "invocations"} <= set(meta):
        raise CorruptFileError(f"{meta_path} is not a reproduction record")
    exp = experiment(meta["experiment"])
    preset = exp.presets[meta["preset"]]
    missing = missing_runs(exp, out, preset)
    if missing and not allow_incomplete:
        shown = ", ".join(missing[:3]) + (
            f" and {len(missing) - 3} more" if len(missing) > 3 else ""
        )
        raise SadrlError(
            f"{out} is incomplete: {len(missing)} run(s) of preset {meta['preset']} are missing "
            f"or unevaluated ({shown}); finish it with sadrl reproduce, or pass "
            "--allow-incomplete"
        )
    seconds = sum(i["seconds"] for i in meta["invocations"])
    command = meta.get(
        "command", f"sadrl reproduce {meta['experiment']} --preset {meta['preset']} --out {out}"
    )
    report = exp.write_report(out, preset, seconds, command)
    return mark_incomplete(report, missing), missing


def _load() -> float | None:
    """The machine's 1-minute load average (None where the OS does not give one)."""
    try:
        return float(os.getloadavg()[0])
    except (AttributeError, OSError):
        return None


class _Clock:
    """Keeps this invocation's wall time in ``reproduce.json`` while it runs (every
    ``every`` seconds), so a killed invocation still counts in the total; also the
    highest 1-minute load average seen and the core count, so that a wall time can be
    told measured alone (load at most the cores) or beside other work; and the code that
    ran it (sadrl version, git commit, dirty), so a folder resumed by other code says so."""

    def __init__(self, path: Path, meta: dict[str, Any], every: float = 5.0) -> None:
        self.path, self.meta, self.every = path, meta, every
        self.start = time.perf_counter()
        self.entry: dict[str, Any] = {
            "seconds": 0.0,
            "runs_completed": 0,
            "finished": False,
            "cpus": os.cpu_count(),
            "load_max": _load(),
            **code_identity(),
        }
        meta["invocations"].append(self.entry)
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._beat, name="sadrl-clock", daemon=True)

    def save(self, **fields: Any) -> None:
        with self._lock:
            self.entry["seconds"] = time.perf_counter() - self.start
            load = _load()
            if load is not None:
                self.entry["load_max"] = max(load, self.entry.get("load_max") or 0.0)
            self.entry.update(fields)
            atomic_write_json(self.path, self.meta)

    def _beat(self) -> None:
        while not self._stop.wait(self.every):
            self.save()

    def __enter__(self) -> _Clock:
        self.save()
        self._thread.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        self._stop.set()
        self._thread.join()
        self.save()


def _check_out(out: Path, name: str, preset: str) -> dict[str, Any]:
    """The folder's reproduction record, or a new one for a new or empty folder (or one
    holding only reproductions copied in for reuse); anything else (a folder that is not
    a reproduction, or one of another experiment or preset) is refused."""
    meta_path = out / "reproduce.json"
    if out.is_symlink() and not out.exists():
        raise OutputError(f"{out} is a dangling symbolic link")
    if out.exists() and not out.is_dir():
        raise OutputError(f"{out} is not a folder")
    if meta_path.is_file():
        meta = read_json(meta_path)
        if not isinstance(meta, dict) or not {"experiment", "preset", "invocations"} <= set(meta):
            raise CorruptFileError(f"{meta_path} is not a reproduction record")
        if (canonical(meta["experiment"]), meta["preset"]) != (canonical(name), preset):
            raise ConfigMismatchError(
                f"{out} holds the {meta['experiment']} reproduction at preset "
                f"{meta['preset']}; use another --out"
            )
        return meta
    entries = list(out.iterdir()) if out.is_dir() else []
    # reproductions copied in to be reused (e.g. OUT/agw and OUT/sam for adversaries)
    nested = all(e.is_dir() and (e / "reproduce.json").is_file() for e in entries)
    if entries and not nested:
        raise OutputError(
            f"{out} is not empty and is not a reproduction (no reproduce.json); use a new or "
            "empty --out"
        )
    return {"experiment": name, "preset": preset, "invocations": []}


def reproduce(
    name: str,
    preset: str,
    out: Path | str,
    *,
    workers: int | None = None,
    progress: bool = True,
    command: str | None = None,
    executor: str = "local",
    executor_options: dict[str, Any] | None = None,
    strict_provenance: bool = False,
) -> Path:
    """Run (or resume) experiment ``name`` at ``preset`` into ``out``; returns report.md.

    ``reproduce.json`` is written before any work starts (so a resume with another
    preset is refused even after an early kill) and keeps every invocation's wall time,
    killed ones included, and the code that ran it. With ``strict_provenance``, finished
    runs made by another sadrl version or git commit are refused, not reused with a
    warning (:func:`~sadrl.runtime.provenance.provenance_policy`).
    """
    name = canonical(name)
    exp = experiment(name)
    if preset not in exp.presets:
        raise UnknownNameError(f"unknown preset {preset!r}; choose one of {', '.join(exp.presets)}")
    pool = make_executor(workers, executor, executor_options)
    out = Path(out).absolute() if executor != "local" else Path(out)
    with provenance_policy(strict_provenance):
        return _reproduce_into(name, preset, out, pool, progress, command)[0]


def reproduce_part(
    name: str,
    preset: str,
    out: Path,
    *,
    executor: Executor,
    progress: bool = True,
    command: str | None = None,
) -> int:
    """Run (or resume) experiment ``name`` at ``preset`` into ``out`` as a reproduction of
    its own (its ``reproduce.json``, report and figures) on ``executor``: one part of a
    composite reproduction (``sadrl reproduce all``). Returns the runs completed."""
    exp = experiment(canonical(name))
    if preset not in exp.presets:
        raise UnknownNameError(f"unknown preset {preset!r}; choose one of {', '.join(exp.presets)}")
    return _reproduce_into(canonical(name), preset, out, executor, progress, command)[1]


def _reproduce_into(
    name: str, preset: str, out: Path, pool: Executor, progress: bool, command: str | None
) -> tuple[Path, int]:
    exp = experiment(name)
    meta = _check_out(out, name, preset)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(f"cannot write to {out}: {err.strerror or err}") from None
    meta_path = out / "reproduce.json"
    command = command or meta.get("command") or shlex.join(["sadrl", *sys.argv[1:]])
    meta["command"] = command
    p = exp.presets[preset]
    with _Clock(meta_path, meta) as clock:
        completed = exp.run(out, p, executor=pool, progress=progress)
        clock.save(runs_completed=completed)
        total = sum(i["seconds"] for i in meta["invocations"])
        report = exp.write_report(out, p, total, command)
        clock.save(finished=True)
    return report, completed
