"""The opponent strength each domain is studied at, calibrated on its baselines: the
weakest grid-world observer whose learning version costs the baseline enough, the
shark speed at which the baseline is neither always caught by the lead shark nor never
(the horizon study's), and the speed at which it is neither always caught by the
learning shark nor never (SaM's exploitability, ``exploitability@calibrated``).

The calibration file (:data:`CALIBRATION_FILE`) holds one entry per part of
:data:`PARTS`; one written by older code that lacks a part gets that part, and only
it, computed and added (:func:`calibrate`)."""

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
    "LEARNING_RULE",
    "MET_RANGE",
    "PARTS",
    "SAM_LEARNING",
    "CalibrationTask",
    "baseline_runs",
    "calibrate",
    "calibration_task",
    "choose_strength",
    "missing_parts",
]

#: The calibrated observer is the weakest that costs the baseline at least this much
#: goal rate (static observer − learning observer at the same strength).
EXPLOIT_TARGET = 0.25
CALIBRATION_FILE = "calibration.json"
#: The calibration file's key of the learning shark's speed (SaM's exploitability).
SAM_LEARNING = "sam_learning"
#: The parts of the calibration file: part -> the domain whose baselines it is made on.
PARTS: dict[str, str] = {"agw": "agw", "sam": "sam", SAM_LEARNING: "sam"}
#: A SaM speed's rule is "met" when the baseline's win rate there lies in this range.
MET_RANGE = (0.2, 0.8)
#: The learning shark's rule, stated before any run (issue 29, section 2): at the env's
#: default speed the learning shark catches nearly every minnow, so the exploitability
#: of every agent sat at its ceiling and could not tell agents apart.
LEARNING_RULE = (
    "the shark speed (of those tried) at which the baseline's mean win rate against the "
    "learning shark (after the study's warm-up) is nearest 0.5, ties to the faster speed; "
    f"met when that rate lies in [{MET_RANGE[0]:g}, {MET_RANGE[1]:g}]"
)


@dataclass(frozen=True)
class CalibrationTask:
    """The baseline of one seed against the opponents of one strength, for one part of
    the calibration (:data:`PARTS`; ``""``: the domain's own part)."""

    run_dir: str
    domain: str
    level: tuple[float, ...]
    episodes: int
    warmup: int
    part: str = ""


def calibration_task(task: CalibrationTask) -> dict[str, Any]:
    """Success of a baseline agent at one strength: AGW against the static and the
    learning observer; SaM against the lead shark, or (part :data:`SAM_LEARNING`) the
    learning shark after the warm-up, on sampled actions as SaM's other plays."""
    config, model = load_run_model(Path(task.run_dir))
    exploit = EXPLOITING[config.env]
    static = with_env(without(config, exploit), **strength_kwargs(task.domain, task.level))
    part = task.part or task.domain
    row: dict[str, Any] = {"domain": task.domain, "part": part, "seed": config.seed}
    row["level"] = list(task.level)
    if part == SAM_LEARNING:
        cfg = with_env(static, **exploit)
        frame = evaluate_model(
            model, cfg, task.episodes, deterministic=sam.DETERMINISTIC_EVAL, warmup=task.warmup
        )
        row["learning"] = float((frame["task_outcome"] > 0).mean())
    elif task.domain == "agw":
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


def _nearest_half(wins: dict[tuple[float, ...], float]) -> tuple[float, ...]:
    """The speed whose win rate is nearest 0.5, ties (to 1e-9) to the faster speed."""
    return min(wins, key=lambda lv: (round(abs(wins[lv] - 0.5), 9), -lv[0]))


def choose_strength(rows: pd.DataFrame, domain: str, target: float = EXPLOIT_TARGET):
    """The calibrated strength from the baseline's rows, the rule, and whether it was met.

    ``domain`` names the part of the calibration (:data:`PARTS`).
    AGW: the weakest strength (in the order tried) at which the baseline's mean
    exploitability reaches ``target``; if none does, the one with the largest (not met).
    SaM: the speed whose mean win rate against the lead shark is nearest 0.5, ties to
    the faster (met when that rate lies in [0.2, 0.8]). :data:`SAM_LEARNING`: the same
    against the learning shark (:data:`LEARNING_RULE`, column ``learning``).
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
    column = "learning" if domain == SAM_LEARNING else "lead"
    wins = {lv: float(g[column].mean()) for lv, g in means.items()}
    level = _nearest_half(wins)
    if domain == SAM_LEARNING:
        rule = LEARNING_RULE
    else:
        rule = (
            "the shark speed at which the baseline's win rate against the lead shark is nearest 0.5"
        )
    return level, rule, bool(MET_RANGE[0] <= wins[level] <= MET_RANGE[1])


def baseline_runs(out: Path, preset: AdversaryPreset, domain: str) -> list[Path]:
    """The run folders of the domain's λ = 0 agents (trained against the static one)."""
    return [
        out / domain / "runs" / run_name(c)
        for c in static_configs(domain, preset, out)
        if c.lam == 0.0
    ]


def _tasks(out: Path, preset: AdversaryPreset, parts: list[str]) -> list[CalibrationTask]:
    """Every baseline at every strength tried, for each of ``parts`` (in the order of
    :data:`PARTS`): AGW observers, SaM speeds against the lead shark, then against the
    learning shark (after the study's warm-up)."""
    tasks = []
    for part in (p for p in PARTS if p in parts):
        domain = PARTS[part]
        levels = [tuple(lv) for lv in preset.strengths] if domain == "agw" else preset.speeds
        warmup = 0 if part == "sam" else preset.warmup
        tasks += [
            CalibrationTask(
                str(r),
                domain,
                lv if domain == "agw" else (lv,),
                preset.eval_episodes,
                warmup,
                "" if part == domain else part,
            )
            for lv in levels
            for r in baseline_runs(out, preset, domain)
        ]
    return tasks


def missing_parts(out: Path) -> list[str]:
    """The parts of :data:`PARTS` that ``out``'s calibration file lacks (all of them
    when there is none; an older file may lack :data:`SAM_LEARNING`)."""
    path = out / CALIBRATION_FILE
    found = read_json(path) if path.is_file() else {}
    return [p for p in PARTS if p not in found]


def _row_parts(frame: pd.DataFrame) -> pd.Series:
    """Each calibration row's part (rows written before parts were recorded: their
    domain's)."""
    if "part" not in frame:
        return frame["domain"]
    return frame["part"].where(frame["part"].notna(), frame["domain"])


def calibrate(
    out: Path, preset: AdversaryPreset, executor: Executor, progress: bool = True
) -> dict[str, Any]:
    """Calibrate each domain's opponent strength on its baselines (cached).

    A calibration file that lacks some parts (written by older code, before the
    learning shark was calibrated) keeps what it has: only the missing parts' tasks are
    run, and their rows and choices are added to the file (written atomically)."""
    path = out / CALIBRATION_FILE
    result: dict[str, Any] = read_json(path) if path.is_file() else {"rows": []}
    todo = missing_parts(out)
    if not todo:
        return result
    rows = []
    for task, outcome in executor.map_unordered(calibration_task, _tasks(out, preset, todo)):
        if not outcome.ok:
            raise RunFailedError(f"calibration of {task.run_dir} failed: {outcome.error}")
        rows.append(outcome.result)
    frame = pd.DataFrame(rows)
    order = {"agw": [tuple(v) for v in preset.strengths], "sam": [(v,) for v in preset.speeds]}
    for name in (p for p in PARTS if p in todo):
        domain = PARTS[name]
        part = frame[_row_parts(frame) == name].copy()
        part["_k"] = [order[domain].index(tuple(v)) for v in part["level"]]
        part = part.sort_values(["_k", "seed"]).drop(columns="_k")
        level, rule, met = choose_strength(part, name)
        result[name] = {"level": list(level), "rule": rule, "met": met}
        if progress:
            print(f"calibrated {name}: {level} ({'met' if met else 'not met'})")
    result["rows"] = [*result.get("rows", []), *rows]
    atomic_write_json(path, result)
    return result
