"""The opponent strength each domain is studied at, calibrated on its baselines: the
weakest grid-world observer whose learning version costs the baseline enough, and the
shark speed at which the baseline is neither always caught nor never."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from sadrl.errors import RunFailedError
from sadrl.experiments import sam
from sadrl.experiments.opponents.configs import (
    static_configs,
    strength_kwargs,
    with_env,
    without,
)
from sadrl.experiments.opponents.presets import (
    CONTROLS,
    DOMAINS,
    EXPLOITING,
    AdversaryPreset,
)
from sadrl.runtime.evaluation import evaluate_model, load_run_model
from sadrl.runtime.executors import Executor
from sadrl.runtime.storage import atomic_write_json, read_json
from sadrl.training.run import run_name

__all__ = [
    "CALIBRATION_FILE",
    "EXPLOIT_TARGET",
    "CalibrationTask",
    "baseline_runs",
    "calibrate",
    "calibration_task",
    "choose_strength",
]

#: The calibrated observer is the weakest that costs the baseline at least this much
#: goal rate (static observer − learning observer at the same strength).
EXPLOIT_TARGET = 0.25
CALIBRATION_FILE = "calibration.json"


@dataclass(frozen=True)
class CalibrationTask:
    """The baseline of one seed against the opponents of one strength."""

    run_dir: str
    domain: str
    level: tuple[float, ...]
    episodes: int
    warmup: int


def calibration_task(task: CalibrationTask) -> dict[str, Any]:
    """Success of a baseline agent at one strength: AGW against the static and the
    learning observer; SaM against the lead shark."""
    config, model = load_run_model(Path(task.run_dir))
    exploit = EXPLOITING[config.env]
    static = with_env(without(config, exploit), **strength_kwargs(task.domain, task.level))
    row: dict[str, Any] = {"domain": task.domain, "seed": config.seed, "level": list(task.level)}
    if task.domain == "agw":
        for name, cfg, warm in (
            ("static", static, 0),
            ("learning", with_env(static, **exploit), task.warmup),
        ):
            frame = evaluate_model(model, cfg, task.episodes, deterministic=True, warmup=warm)
            row[name] = float(frame["success"].astype(float).mean())
        row["exploitability"] = row["static"] - row["learning"]
    else:
        cfg = with_env(static, **CONTROLS[config.env])
        frame = evaluate_model(model, cfg, task.episodes, deterministic=sam.DETERMINISTIC_EVAL)
        row["lead"] = float((frame["task_outcome"] > 0).mean())
    return row


def choose_strength(rows: pd.DataFrame, domain: str, target: float = EXPLOIT_TARGET):
    """The calibrated strength from the baseline's rows, the rule, and whether it was met.

    AGW: the weakest strength (in the order tried) at which the baseline's mean
    exploitability reaches ``target``; if none does, the one with the largest (not met).
    SaM: the speed whose mean win rate against the lead shark is nearest 0.5 (met when
    that rate lies in [0.2, 0.8]).
    """
    levels = list(dict.fromkeys(tuple(v) for v in rows["level"]))
    means = {lv: rows[[tuple(v) == lv for v in rows["level"]]] for lv in levels}
    if domain == "agw":
        gains = {lv: float(g["exploitability"].mean()) for lv, g in means.items()}
        reached = [lv for lv in levels if gains[lv] >= target]
        level = reached[0] if reached else max(levels, key=lambda lv: gains[lv])
        rule = (
            f"the weakest observer (in the order tried) whose learning version costs the "
            f"baseline at least {target:.2f} goal rate against the static one at the same "
            "strength"
        )
        return level, rule, bool(reached)
    wins = {lv: float(g["lead"].mean()) for lv, g in means.items()}
    level = min(levels, key=lambda lv: (abs(wins[lv] - 0.5), -lv[0]))
    rule = "the shark speed at which the baseline's win rate against the lead shark is nearest 0.5"
    return level, rule, bool(0.2 <= wins[level] <= 0.8)


def baseline_runs(out: Path, preset: AdversaryPreset, domain: str) -> list[Path]:
    """The run folders of the domain's λ = 0 agents (trained against the static one)."""
    return [
        out / domain / "runs" / run_name(c)
        for c in static_configs(domain, preset, out)
        if c.lam == 0.0
    ]


def _tasks(out: Path, preset: AdversaryPreset) -> list[CalibrationTask]:
    """Every baseline at every strength tried: AGW observers, then SaM speeds."""
    return [
        CalibrationTask(str(r), "agw", tuple(lv), preset.eval_episodes, preset.warmup)
        for lv in preset.strengths
        for r in baseline_runs(out, preset, "agw")
    ] + [
        CalibrationTask(str(r), "sam", (v,), preset.eval_episodes, 0)
        for v in preset.speeds
        for r in baseline_runs(out, preset, "sam")
    ]


def calibrate(
    out: Path, preset: AdversaryPreset, executor: Executor, progress: bool = True
) -> dict[str, Any]:
    """Calibrate each domain's opponent strength on its baselines (cached)."""
    path = out / CALIBRATION_FILE
    if path.is_file():
        return read_json(path)
    rows = []
    for task, outcome in executor.map_unordered(calibration_task, _tasks(out, preset)):
        if not outcome.ok:
            raise RunFailedError(f"calibration of {task.run_dir} failed: {outcome.error}")
        rows.append(outcome.result)
    result: dict[str, Any] = {"rows": rows}
    frame = pd.DataFrame(rows)
    order = {"agw": [tuple(v) for v in preset.strengths], "sam": [(v,) for v in preset.speeds]}
    for domain in DOMAINS:
        part = frame[frame["domain"] == domain].copy()
        part["_k"] = [order[domain].index(tuple(v)) for v in part["level"]]
        part = part.sort_values(["_k", "seed"]).drop(columns="_k")
        level, rule, met = choose_strength(part, domain)
        result[domain] = {"level": list(level), "rule": rule, "met": met}
        if progress:
            print(f"calibrated {domain}: {level} ({'met' if met else 'not met'})")
    atomic_write_json(path, result)
    return result
