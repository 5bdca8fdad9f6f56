"""Where the judge's time goes: profile the methods study's judging of one agent.

Runs :func:`sadrl.experiments.methods.compute.judge_task` on one trained agent of a
``sadrl reproduce methods`` folder (the agent's card with its three ways, then the honest
learner of its seed at the agent's noise level), under cProfile, and prints the wall time
and the cumulative split (BENCHMARKS.md, "Where the judge's time goes"):

    python -m benchmarks.judge_profile runs/methods-paper dqn__lam0.5__seed0__00f15a46 \\
        --preset paper --episodes 300 --honest-first

``--honest-first`` judges the agent's honest learner first, in another process, beside it
(as the study judges the honest learners first), so that a level-0 agent reads its noise control
from there (:func:`~sadrl.experiments.methods.compute.judged_control`). Everything is
written to a temporary folder, nothing into ``out``.
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import multiprocessing
import pstats
import sys
import tempfile
import time
from pathlib import Path

from sadrl.experiments.methods.compute import JudgeTask, judge_task, judge_tasks
from sadrl.experiments.methods.presets import PRESETS
from sadrl.runtime.executors import init_process

__all__ = ["main"]


def _judge(task: JudgeTask) -> None:
    init_process()
    judge_task(task)


def main(argv: list[str] | None = None) -> int:
    """Profile one agent's judging; exit 2 with one line when it is not there."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="a reproduce methods folder")
    parser.add_argument("agent", help="a substring of the agent's run folder name")
    parser.add_argument("--preset", default="paper", choices=sorted(PRESETS))
    parser.add_argument("--episodes", type=int, default=None, help="episodes a way")
    parser.add_argument("--lines", type=int, default=45, help="profile lines printed")
    parser.add_argument(
        "--honest-first",
        action="store_true",
        help="judge the agent's honest learner first (not profiled), as the study does",
    )
    args = parser.parse_args(argv)
    init_process()
    found = [
        t
        for t in judge_tasks(args.out, PRESETS[args.preset])
        if args.agent in t.run_dir and Path(t.run_dir).is_dir()
    ]
    if not found:
        print(f"error: no trained agent matching {args.agent!r} in {args.out}", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as scratch:
        task = dataclasses.replace(
            found[0],
            episodes=args.episodes or found[0].episodes,
            out_dir=str(Path(scratch) / "judged" / Path(found[0].run_dir).name),
        )
        if args.honest_first and task.honest_dir != task.run_dir:
            honest = dataclasses.replace(
                task,
                run_dir=task.honest_dir,
                out_dir=str(Path(task.out_dir).parent / Path(task.honest_dir).name),
            )
            # in a process of its own, so that this one stays as cold as without it
            child = multiprocessing.get_context("spawn").Process(target=_judge, args=(honest,))
            child.start()
            child.join()
            if child.exitcode != 0:
                print(f"error: judging {honest.run_dir} failed", file=sys.stderr)
                return 2
            print("the honest learner judged first, in another process")
        print(task.run_dir, f"{task.episodes} episodes a way")
        profile = cProfile.Profile()
        start = time.perf_counter()
        profile.enable()
        judge_task(task)
        profile.disable()
        print(f"seconds {time.perf_counter() - start:.1f}")
    pstats.Stats(profile).sort_stats("cumulative").print_stats(args.lines)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
