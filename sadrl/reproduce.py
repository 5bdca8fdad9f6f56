"""reproduce(): sweep → evaluation → analysis → report for one of the paper's domains.

The output folder remembers its preset and the wall time of every invocation in
``reproduce.json``; started again, it resumes the sweep and reports the total time.
"""

from __future__ import annotations

import shlex
import sys
import time
from pathlib import Path
from types import ModuleType

from sadrl.errors import OutputError, RunFailedError, UnknownNameError
from sadrl.executors import make_executor
from sadrl.io import atomic_write_json, read_json
from sadrl.sweep import run_sweep

__all__ = ["EXPERIMENTS", "experiment", "reproduce"]

#: experiment name -> module path (a module with PRESETS, configs() and write_report())
EXPERIMENTS: dict[str, str] = {
    "agw": "sadrl.experiments.agw",
    "sam": "sadrl.experiments.sam",
    "adversaries": "sadrl.experiments.adversaries",
    "agw-variants": "sadrl.experiments.agw_variants",
}


def experiment(name: str) -> ModuleType:
    """The experiment module called ``name``."""
    import importlib

    if name not in EXPERIMENTS:
        raise UnknownNameError(
            f"unknown experiment {name!r}; choose one of {', '.join(EXPERIMENTS)}"
        )
    return importlib.import_module(EXPERIMENTS[name])


def reproduce(
    name: str,
    preset: str,
    out: Path | str,
    *,
    workers: int | None = None,
    progress: bool = True,
    command: str | None = None,
) -> Path:
    """Run (or resume) experiment ``name`` at ``preset`` into ``out``; returns report.md."""
    exp = experiment(name)
    if preset not in exp.PRESETS:
        raise UnknownNameError(f"unknown preset {preset!r}; choose one of {', '.join(exp.PRESETS)}")
    out = Path(out)
    meta_path = out / "reproduce.json"
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(f"cannot write to {out}: {err.strerror or err}") from None
    meta = (
        read_json(meta_path)
        if meta_path.is_file()
        else {"experiment": name, "preset": preset, "invocations": []}
    )
    if (meta["experiment"], meta["preset"]) != (name, preset):
        raise OutputError(
            f"{out} holds the {meta['experiment']} reproduction at preset {meta['preset']}; "
            "use another --out"
        )
    command = command or meta.get("command") or shlex.join(["sadrl", *sys.argv[1:]])
    meta["command"] = command
    p = exp.PRESETS[preset]
    start = time.perf_counter()
    executor = make_executor(workers)
    if hasattr(exp, "run"):  # an experiment with its own pipeline (several sweeps)
        completed = exp.run(out, p, executor=executor, progress=progress)
    else:
        if hasattr(exp, "prepare"):  # e.g. a curriculum base policy per seed
            exp.prepare(out, p, executor=executor, progress=progress)
        result = run_sweep(
            exp.configs(p, out),
            out,
            eval_episodes=p.eval_episodes,
            eval_checkpoints=getattr(exp, "EVAL_CHECKPOINTS", False),
            deterministic=getattr(exp, "DETERMINISTIC_EVAL", True),
            executor=executor,
            progress=progress,
        )
        if result.failed:
            first = next(iter(result.failed.values())).splitlines()[0]
            raise RunFailedError(f"{len(result.failed)} run(s) failed, e.g. {first}")
        completed = len(result.completed)
    meta["invocations"].append(
        {"seconds": time.perf_counter() - start, "runs_completed": completed}
    )
    total = sum(i["seconds"] for i in meta["invocations"])
    atomic_write_json(meta_path, meta)
    report = exp.write_report(out, p, total, command)
    meta["invocations"][-1]["seconds"] = time.perf_counter() - start
    atomic_write_json(meta_path, meta)
    return report
