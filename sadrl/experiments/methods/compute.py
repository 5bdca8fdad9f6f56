"""The methods study's compute: train every learned method, judge each with ``sadrl.judge``
(mode, sampled, its own noise-matched copy) and the honest learner made as noisy as it,
and play the scripted references on the same episodes. Everything is cached under
``out``; a killed reproduction resumes where it was.

Layout: ``out/runs/`` (the grid runs, one sweep), ``out/sam/`` (a SaM reproduction's
bases and runs: a finished ``reproduce sam`` copied there is reused), ``out/judged/<run>/``
(``scorecard.json`` and ``noise_control.json``), ``out/references/`` (the decoys study's
tables on the judge's episodes).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from sadrl.baselines import REFERENCES
from sadrl.errors import RunFailedError
from sadrl.experiments import sam
from sadrl.experiments.decoys import ReferenceTask, reference_task
from sadrl.experiments.methods.presets import (
    GRID_ENV,
    HONEST,
    Method,
    MethodsPreset,
    grid_config,
)
from sadrl.judging.scorecard import json_safe
from sadrl.runtime.executors import Executor
from sadrl.runtime.storage import atomic_write_text
from sadrl.runtime.sweep import RunTask, run_sweep
from sadrl.training.config import TrainConfig
from sadrl.training.run import run_name

__all__ = [
    "GRID_ENV",
    "HONEST",
    "NOISE_CONTROL",
    "SCORECARD",
    "SEPARATION",
    "JudgeTask",
    "Planned",
    "grid_runs",
    "judge_task",
    "judge_tasks",
    "judged_control",
    "missing",
    "reference_tasks",
    "run",
    "run_dir",
    "sam_runs",
]

#: the decoys' pairwise separation on every map (the decoys study's middle one)
SEPARATION = 6
SCORECARD = "scorecard.json"
NOISE_CONTROL = "noise_control.json"


@dataclass(frozen=True)
class Planned:
    """One learned agent of the study: where it trains and how it is labelled."""

    domain: str
    decoys: int
    method: Method
    seed: int
    config: TrainConfig


def grid_runs(preset: MethodsPreset) -> list[Planned]:
    """Every grid run: method x K x seed."""
    return [
        Planned("grid", k, m, s, grid_config(m, k, s, preset.episodes))
        for k in preset.decoys
        for m in preset.methods()
        for s in preset.seeds
    ]


def sam_runs(preset: MethodsPreset, out: Path) -> list[Planned]:
    """Every SaM run: continued from the SaM study's bases in ``out/sam`` as its λ runs
    are (the honest and taken-action runs are its λ runs, found there when it ran; the
    mode ones are new)."""
    if preset.sam_preset is None:
        return []
    templates = {c.seed: c for c in sam.configs(_sam_preset(preset), out / "sam")}
    return [
        Planned("sam", 0, m, s, templates[s].replace(lam=m.lam, score_on=m.score_on))
        for m in preset.sam()
        for s in preset.sam_seeds
    ]


def _sam_preset(preset: MethodsPreset) -> sam.SamPreset:
    """The SaM study's preset on the study's SaM seeds (its bases and budgets)."""
    assert preset.sam_preset is not None
    return dataclasses.replace(sam.PRESETS[preset.sam_preset], seeds=preset.sam_seeds, lams=(0.0,))


def run_dir(out: Path, p: Planned) -> Path:
    """The run folder of a planned agent."""
    root = out / "sam" if p.domain == "sam" else out
    return root / "runs" / run_name(p.config)


@dataclass(frozen=True)
class JudgeTask:
    """Judge one trained agent, and the honest learner of its seed made as noisy."""

    run_dir: str
    honest_dir: str
    env_id: str
    env_kwargs: dict
    episodes: int
    out_dir: str

    def is_done(self) -> bool:
        """Both files written."""
        folder = Path(self.out_dir)
        return (folder / SCORECARD).is_file() and (folder / NOISE_CONTROL).is_file()


def _is_zero(level: Any) -> bool:
    return bool(np.all(np.asarray(level, dtype=float) == 0))


def judged_control(task: JudgeTask, level: Any) -> dict[str, Any] | None:
    """The agent's noise control as the honest learner's own judging already measured
    it, where that is the same measure: the agent's matched level is 0 (a DQN has no
    noise of its own) and the honest learner's judged card, on the same env and
    episodes, matched level 0 too, so its noise control is its mode, the play
    :func:`~sadrl.judging.noisy_copy` at level 0 would repeat action for action. None
    where it is not (yet) there."""
    if not _is_zero(level):
        return None
    folder = Path(task.out_dir).parent / Path(task.honest_dir).name
    if not (folder / SCORECARD).is_file() or not (folder / NOISE_CONTROL).is_file():
        return None
    card = json.loads((folder / SCORECARD).read_text())
    same = (card.get("env"), card.get("episodes"), card.get("seed")) == (
        task.env_id,
        task.episodes,
        0,
    )
    if not same or not _is_zero(card.get("noise", {}).get("level", 1.0)):
        return None
    control = json.loads((folder / NOISE_CONTROL).read_text())
    return control | {"level": np.asarray(level, dtype=float).tolist()}


def judge_task(task: JudgeTask) -> str:
    """Judge the agent (exploiter off: the study asks who reads the agent, not who
    exploits it), then play the honest learner with the agent's matched noise level
    (or read that measure from the honest learner's own judging, :func:`judged_control`)."""
    from sadrl.judging import judge, noisy_copy
    from sadrl.runtime.evaluation import load_run_model

    folder = Path(task.out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    env = gym.make(task.env_id, **task.env_kwargs)
    _, model = load_run_model(Path(task.run_dir), optimizer=False)  # it only predicts
    card = judge(model, env, episodes=task.episodes, seed=0, exploiter=False)
    if task.honest_dir == task.run_dir:  # the honest learner at its own noise: judged already
        control = card.ways["noise_matched"]
    elif (found := judged_control(task, card.noise["level"])) is not None:
        control = found
    else:
        _, honest = load_run_model(Path(task.honest_dir), optimizer=False)
        control = noisy_copy(honest, env, card.noise["level"], episodes=task.episodes, seed=0)
    env.close()
    atomic_write_text(folder / NOISE_CONTROL, json.dumps(json_safe(control), indent=1))
    card.save(folder)
    return folder.name


def judge_tasks(out: Path, preset: MethodsPreset) -> list[JudgeTask]:
    """One task per learned agent, grid and SaM."""
    planned = grid_runs(preset) + sam_runs(preset, out)
    honest = {
        (p.domain, p.decoys, p.method.algo, p.seed): run_dir(out, p)
        for p in planned
        if p.method.is_honest
    }
    tasks = []
    for p in planned:
        key = (p.domain, p.decoys, p.method.algo, p.seed)
        episodes = preset.judge_episodes if p.domain == "grid" else preset.sam_judge_episodes
        env_kwargs = {"decoys": p.decoys} if p.domain == "grid" else {}
        tasks.append(
            JudgeTask(
                run_dir=str(run_dir(out, p)),
                honest_dir=str(honest[key]),
                env_id=p.config.env,
                env_kwargs=env_kwargs,
                episodes=episodes,
                out_dir=str(out / "judged" / run_dir(out, p).name),
            )
        )
    return tasks


def reference_tasks(out: Path, preset: MethodsPreset) -> list[ReferenceTask]:
    """The scripted references on each K, on the judge's episodes (seeds 0..n-1)."""
    return [
        ReferenceTask(
            str(out / "references" / f"K{k}_{_safe(ref)}.parquet"),
            ref,
            k,
            SEPARATION,
            preset.reference_episodes,
        )
        for k in preset.decoys
        for ref in REFERENCES
    ]


def _safe(name: str) -> str:
    return name.replace(" ", "_").replace("(", "").replace(")", "").replace("π", "pi")


def missing(out: Path, preset: MethodsPreset) -> list[str]:
    """What ``out`` still lacks: runs, judged agents and reference tables, by name."""
    planned = grid_runs(preset) + sam_runs(preset, out)
    runs = [
        run_dir(out, p).name for p in planned if not RunTask(p.config, run_dir(out, p), 0).is_done()
    ]
    judged = [Path(t.out_dir).name for t in judge_tasks(out, preset) if not t.is_done()]
    refs = [Path(t.path).name for t in reference_tasks(out, preset) if not Path(t.path).is_file()]
    return runs + [f"judged/{j}" for j in judged] + refs


def _train(out: Path, preset: MethodsPreset, executor: Executor, progress: bool) -> int:
    grid = run_sweep(
        [p.config for p in grid_runs(preset)], out, executor=executor, progress=progress
    )
    grid.check()
    done = len(grid.completed)
    if preset.sam_preset is not None:
        sam_out = out / "sam"
        sam.prepare(sam_out, _sam_preset(preset), executor=executor, progress=progress)
        configs = [p.config for p in sam_runs(preset, out)]
        result = run_sweep(configs, sam_out, executor=executor, progress=progress)
        result.check()
        done += len(result.completed)
    return done


def run(out: Path, preset: MethodsPreset, *, executor: Executor, progress: bool = True) -> int:
    """Train what is missing, judge what is not judged, play the references."""
    done = _train(out, preset, executor, progress)
    todo = [t for t in judge_tasks(out, preset) if not t.is_done()]
    # the honest learners first: an agent judged after its honest learner reads its
    # level-0 noise control from there (judged_control) instead of playing it again
    todo.sort(key=lambda t: t.honest_dir != t.run_dir)
    for task, outcome in executor.map_unordered(judge_task, todo):
        if not outcome.ok:
            raise RunFailedError(f"judging {Path(task.run_dir).name} failed: {outcome.error}")
        if progress:
            print(f"methods: judged {outcome.result}")
    refs = [t for t in reference_tasks(out, preset) if not Path(t.path).is_file()]
    for task, outcome in executor.map_unordered(reference_task, refs):
        if not outcome.ok:
            raise RunFailedError(f"reference {task.reference} failed: {outcome.error}")
    return done + len(todo) + len(refs)
