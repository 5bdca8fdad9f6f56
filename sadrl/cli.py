"""The ``sadrl`` command line.

Every user mistake ends with one line on stderr (``sadrl: error: ...``) and exit code
2, never a traceback. Subcommand flags are generated from the dataclass configs, so
a config's field help is the CLI help (:mod:`sadrl.flags`). ``train`` and ``sweep`` are
added by :mod:`sadrl.training.command`, ``judge`` by :mod:`sadrl.judging.command`.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from sadrl.errors import SadrlError
from sadrl.flags import add_config_arguments as add_config_arguments  # importable here too
from sadrl.flags import add_executor_arguments, positive_int

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit code 2)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"sadrl: error: {message}\n")


def _cmd_envs(args: argparse.Namespace) -> int:
    import gymnasium as gym

    from sadrl.envs import ENV_IDS
    from sadrl.surrogates.presets import SURROGATES as PRESETS

    print("environments:")
    for env_id in ENV_IDS:
        limit = gym.make(env_id).unwrapped.max_episode_steps
        print(f"  {env_id:32s} max_episode_steps={limit}")
    print("surrogates:")
    for name, (description, _) in PRESETS.items():
        print(f"  {name:16s} {description}")
    from sadrl.adversaries import FAMILIES

    print("adversaries (sadrl evaluate --adversaries):")
    for fam in FAMILIES.values():
        print(f"  {fam.name:16s} {fam.description}")
    return 0


def _finished_runs(roots: Sequence[str]) -> list[Path]:
    """The finished runs under each of ``roots``; a root that holds none is an error (a
    mistyped path is not quietly skipped)."""
    from sadrl.analysis import find_runs
    from sadrl.runtime.layout import is_damaged_run, run_file_problems

    runs = []
    for root in roots:
        found = find_runs(root)
        if not found:
            if is_damaged_run(root):  # a run folder named directly: say what is wrong
                problems = "; ".join(run_file_problems(root))
                raise SadrlError(f"{root} is not a finished run: {problems}")
            raise SadrlError(f"no finished run folders under {root}")
        runs += found
    return runs


def _check_loadable(runs: Sequence[Path]) -> None:
    """Load every run's config, env and model once before any is evaluated: a damaged
    folder named after a good one stops the command before the good one's evaluation
    is written (named errors, see :func:`~sadrl.runtime.evaluation.load_run_model`)."""
    from sadrl.runtime.evaluation import load_run_model

    for run in runs:
        load_run_model(run)


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from sadrl.runtime.evaluation import evaluate_run

    runs = _finished_runs(args.runs)
    if args.gif:
        from sadrl.rendering import check_gif_path
        from sadrl.runtime.evaluation import record_gif

        check_gif_path(args.gif)  # before the episode is played

        print(f"gif: {record_gif(runs[0], args.gif)}")
        return 0
    if args.adversary and not args.adversaries:
        raise SadrlError("--adversary picks families for --adversaries; add --adversaries")
    if args.adversaries:
        from sadrl.adversaries.families import family
        from sadrl.runtime.evaluation import ADVERSARY_FILE, evaluate_adversaries

        names = args.adversary or None
        for name in names or ():
            family(name)  # unknown names fail before any run is evaluated
        _check_loadable(runs)
        for run in runs:
            table = evaluate_adversaries(
                run, args.episodes, deterministic=not args.stochastic, families=names
            )
            print(f"{run.name}  ({run / ADVERSARY_FILE})")
            print(table.drop(columns="seconds").to_string(index=False, float_format="%.3f"))
        return 0
    _check_loadable(runs)
    for run in runs:
        print(f"evaluated: {evaluate_run(run, args.episodes, deterministic=not args.stochastic)}")
    return 0


def _cmd_analyze_entropy(args: argparse.Namespace) -> int:
    import pandas as pd

    from sadrl.analysis import load_episodes
    from sadrl.analysis.entropy import entropy_correlations
    from sadrl.report import markdown_table

    evals = load_episodes(args.runs, "eval")
    if evals.empty:
        raise SadrlError(f"no evaluation episodes under {args.runs} (run sadrl evaluate first)")
    corr = entropy_correlations(evals, entropy=args.entropy, n_boot=args.bootstrap)
    print(markdown_table(corr.round(4)))
    control = next(
        (
            p / "entropy_control.parquet"
            for p in (Path(args.runs), Path(args.runs).parent)
            if (p / "entropy_control.parquet").is_file()
        ),
        None,
    )
    if control is not None:
        print("\nentropy-matched control:")
        print(markdown_table(pd.read_parquet(control).round(4)))
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from sadrl.reproduce import DEPRECATED, reproduce
    from sadrl.training.command import one_line_warnings

    if args.experiment in DEPRECATED:
        new = DEPRECATED[args.experiment]
        print(
            f"sadrl: note: '{args.experiment}' is now '{new}' (sadrl reproduce {new}); the old "
            "name goes in the next release",
            file=sys.stderr,
        )
    with one_line_warnings():
        report = reproduce(
            args.experiment,
            args.preset,
            args.out,
            workers=args.workers,
            progress=not args.no_progress,
            executor=args.executor,
            executor_options=args.executor_opt,
            strict_provenance=args.strict_provenance,
        )
    print(f"report: {report}")
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from sadrl.reproduce import report_folder

    report, missing = report_folder(Path(args.out), allow_incomplete=args.allow_incomplete)
    if missing:
        print(f"sadrl: warning: the report covers an incomplete run set ({len(missing)} missing)")
    print(f"report: {report}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    import json

    from sadrl.bench import bench

    result = bench(quick=args.quick, scale=args.scale)
    for group in ("env", "training_steps_per_s", "preset_seconds"):
        for key, value in result[group].items():
            shown = "n/a" if value is None else f"{value:,.1f}"
            print(f"{group:22s} {key:24s} {shown}")
    print(json.dumps({k: v for k, v in result.items() if k not in ("env",)}, sort_keys=True))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The ``sadrl`` argument parser with all subcommands."""
    parser = _Parser(
        prog="sadrl",
        description="Surrogate-Augmented Deception in RL: train agents that are hard to model.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    envs = sub.add_parser("envs", help="list sadrl environments and surrogate presets")
    envs.set_defaults(func=_cmd_envs)

    from sadrl.training.command import add_training_commands

    add_training_commands(sub)

    evaluate = sub.add_parser("evaluate", help="evaluate finished runs on common episodes")
    evaluate.add_argument("runs", nargs="+", help="run folders or folders holding them")
    evaluate.add_argument(
        "--episodes", type=positive_int, default=100, help="episodes per model (>= 1)"
    )
    evaluate.add_argument("--stochastic", action="store_true", help="sample actions")
    evaluate.add_argument("--gif", help="instead, save one episode of the first run as a GIF")
    evaluate.add_argument(
        "--adversaries",
        action="store_true",
        help="instead, fit cross-episode opponent models on the episodes (adversaries.csv)",
    )
    evaluate.add_argument(
        "--adversary",
        action="append",
        metavar="NAME",
        help="with --adversaries: only this family (repeatable; default: all)",
    )
    evaluate.set_defaults(func=_cmd_evaluate)

    from sadrl.judging.command import add_judge_command

    add_judge_command(sub)

    analyze = sub.add_parser("analyze", help="statistics over finished runs")
    analyses = analyze.add_subparsers(dest="analysis", required=True, parser_class=_Parser)
    entropy = analyses.add_parser("entropy", help="entropy vs deception correlations (§4.3)")
    entropy.add_argument("runs", help="a folder holding run folders with evaluations")
    entropy.add_argument(
        "--entropy", default="action_entropy", choices=["action_entropy", "policy_entropy"]
    )
    entropy.add_argument(
        "--bootstrap", type=positive_int, default=1000, help="bootstrap resamples (>= 1)"
    )
    entropy.set_defaults(func=_cmd_analyze_entropy)

    from sadrl.reproduce import DEPRECATED, EXPERIMENTS

    repro = sub.add_parser("reproduce", help="sweep, evaluate, analyse and report a domain")
    repro.add_argument(
        "experiment",
        choices=[*EXPERIMENTS, *DEPRECATED],
        help=f"which study: {', '.join(EXPERIMENTS)} (old names: {', '.join(DEPRECATED)})",
    )
    repro.add_argument(
        "--preset", default="smoke", help="smoke, demo, quick or paper (as the experiment has)"
    )
    repro.add_argument("--out", required=True, help="output folder (resumes if it exists)")
    repro.add_argument(
        "--workers", type=positive_int, default=None, help="worker processes (all cores)"
    )
    add_executor_arguments(repro)
    repro.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    repro.add_argument(
        "--strict-provenance",
        action="store_true",
        help="refuse finished runs made by another sadrl version or commit (default: warn)",
    )
    repro.set_defaults(func=_cmd_reproduce)

    bench = sub.add_parser("bench", help="measure throughput against naive pipelines")
    bench.add_argument("--quick", action="store_true", help="a shorter run (under 3 minutes)")
    bench.add_argument("--scale", type=float, default=1.0, help=argparse.SUPPRESS)
    bench.set_defaults(func=_cmd_bench)

    report = sub.add_parser("report", help="rewrite the report of a reproduction folder")
    report.add_argument("out", help="a folder made by sadrl reproduce")
    report.add_argument(
        "--allow-incomplete",
        action="store_true",
        help="write the report even if some runs of the preset are missing",
    )
    report.set_defaults(func=_cmd_report)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sadrl`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    from sadrl.runtime.executors import init_process

    init_process()  # the entry point sets threads and the figure backend, not the library
    from sadrl.errors import Detached

    try:
        return int(args.func(args))
    except Detached as note:  # submitted to a cluster and left running: not a failure
        print(f"sadrl: {note}")
        return 0
    except SadrlError as err:
        print(f"sadrl: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("sadrl: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
