"""An agent of level-0 noise (a DQN) reads its noise control from its honest learner's
own judging: the same file, byte for byte, as playing the honest learner again."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from sadrl.experiments.methods import GRID_METHODS, grid_config
from sadrl.experiments.methods.compute import (
    NOISE_CONTROL,
    SCORECARD,
    JudgeTask,
    judge_task,
    judged_control,
)
from sadrl.training import make_vec_env
from sadrl.training.algorithms import make_model

EPISODES = 12


def _run(root: Path, method, seed: int) -> Path:
    """An untrained agent's run folder (config and model): enough for the judge."""
    config = grid_config(method, 1, seed, 100)
    folder = root / f"{method.name}-{seed}".replace(" ", "_")
    folder.mkdir(parents=True)
    (folder / "config.json").write_text(json.dumps(config.to_dict()))
    make_model("dqn", make_vec_env(config), seed=seed, algo_kwargs=config.algo_kwargs).save(
        folder / "model.zip"
    )
    return folder


def _task(run: Path, honest: Path, judged: Path) -> JudgeTask:
    return JudgeTask(
        str(run),
        str(honest),
        "sadrl/DecoyGridWorld-v0",
        {"decoys": 1},
        EPISODES,
        str(judged / run.name),
    )


def test_a_level_zero_agent_reads_the_honest_learners_control(tmp_path):
    dqn = [m for m in GRID_METHODS if m.algo == "dqn"]
    honest_method = next(m for m in dqn if m.is_honest)
    agent_method = next(m for m in dqn if not m.is_honest)
    honest, agent = (
        _run(tmp_path / "runs", honest_method, 0),
        _run(tmp_path / "runs", agent_method, 0),
    )
    played, read = tmp_path / "played", tmp_path / "read"
    judge_task(_task(agent, honest, played))  # no honest card beside it: plays the control
    assert judged_control(_task(agent, honest, read), 0.0) is None
    judge_task(_task(honest, honest, read))
    task = _task(agent, honest, read)
    assert judged_control(task, 0.0) is not None
    assert judged_control(task, 0.1) is None  # a noisy agent's control is played
    other_episodes = dataclasses.replace(task, episodes=EPISODES + 1)
    assert judged_control(other_episodes, 0.0) is None  # judged on other episodes
    judge_task(task)
    for name in (NOISE_CONTROL, SCORECARD):
        assert (read / agent.name / name).read_bytes() == (played / agent.name / name).read_bytes()
