"""``sadrl train`` and ``sadrl sweep``: the training commands, their flags made from
:class:`~sadrl.training.config.TrainConfig`'s fields, added to the ``sadrl`` parser by
:mod:`sadrl.cli`."""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from sadrl.flags import (
    add_config_arguments,
    add_executor_arguments,
    config_from_args,
    floats,
    ints,
    non_negative_int,
    positive_int,
    repeated,
)

__all__ = ["add_training_commands", "one_line_warnings"]


def _cmd_train(args: argparse.Namespace) -> int:
    from sadrl.training import TrainConfig, train

    config = config_from_args(TrainConfig, args)
    out = train(config, args.out, progress_bar=not args.no_progress, tensorboard=args.tensorboard)
    print(f"run folder: {out}")
    return 0


def _listed(value: Any, kind: type, name: str) -> list[Any]:
    """A sweep's ``lams``/``seeds`` from a flag or a config file: a list of ``kind``."""
    from sadrl.errors import InvalidParameterError

    values = value if isinstance(value, list) else [value]
    ok = all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and (kind is float or v == int(v))
        for v in values
    )
    if not values or not ok:
        raise InvalidParameterError(f"{name} must be a list of numbers, got {value!r}")
    twice = repeated([kind(v) for v in values])
    if twice is not None:
        raise InvalidParameterError(f"{name} lists {twice} twice: give each value once")
    return [kind(v) for v in values]


@contextmanager
def one_line_warnings() -> Iterator[None]:
    """Within the block, sadrl's own warnings (reused runs of other code, damaged runs
    built again) print as one ``sadrl: warning:`` line on stderr; others as Python prints
    them. (``sadrl reproduce`` can wrap its work in it too.)"""
    with warnings.catch_warnings():
        default = warnings.showwarning

        def show(message, category, filename, lineno, file=None, line=None):
            if category.__module__.startswith("sadrl."):
                print(f"sadrl: warning: {message}", file=sys.stderr)
            else:
                default(message, category, filename, lineno, file, line)

        warnings.showwarning = show
        yield


def _cmd_sweep(args: argparse.Namespace) -> int:
    from sadrl.errors import InvalidParameterError
    from sadrl.runtime.executors import make_executor
    from sadrl.runtime.sweep import check_sweep, grid, run_sweep
    from sadrl.training import TrainConfig

    base = config_from_args(TrainConfig, args, extra=("lams", "seeds", "eval_episodes"))
    if args.lams is None:
        raise InvalidParameterError("the sweep needs its λ values: --lams (or lams in --config)")
    lams = _listed(args.lams, float, "lams")
    seeds = _listed(args.seeds if args.seeds is not None else base.seed, int, "seeds")
    episodes = args.eval_episodes or 0
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 0:
        raise InvalidParameterError(f"eval_episodes must be an integer >= 0, got {episodes!r}")
    configs = grid(base, lams, seeds)  # every (λ, seed) is validated before any run
    # before the executor is made (a Slurm one writes its log folder): every run's
    # config as train() checks it; the device only where the runs start here
    check_sweep(configs, device=args.executor == "local", tensorboard=args.tensorboard)
    with one_line_warnings():
        result = run_sweep(
            configs,
            args.out,
            eval_episodes=episodes,
            executor=make_executor(args.workers, args.executor, args.executor_opt),
            progress=not args.no_progress,
            tensorboard=args.tensorboard,
            strict_provenance=args.strict_provenance,
        )
    print(
        f"sweep: {len(result.completed)} run(s) done, {len(result.skipped)} already finished, "
        f"{len(result.elsewhere)} being built by another process, "
        f"{len(result.failed)} failed ({result.seconds:.0f} s)"
    )
    for name, error in result.failed.items():
        print(f"sadrl: error: run {name} failed: {error.splitlines()[0]}", file=sys.stderr)
    return 1 if result.failed else 0


def _add_tensorboard_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--tensorboard",
        metavar="DIR",
        default=None,
        help="write TensorBoard events live to DIR/<run name>/ (needs sadrl[tensorboard])",
    )


def add_training_commands(sub: Any) -> None:
    """Add ``train`` and ``sweep`` to the ``sadrl`` subcommands ``sub``."""
    from sadrl.training.config import TrainConfig

    train = sub.add_parser("train", help="train one agent through the SAD-RL wrapper")
    add_config_arguments(train, TrainConfig, skip=set())
    train.add_argument("--out", required=True, help="run folder to create (must not exist)")
    train.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    _add_tensorboard_argument(train)
    train.set_defaults(func=_cmd_train)

    sweep = sub.add_parser("sweep", help="train a grid of λ x seed runs on local workers")
    add_config_arguments(sweep, TrainConfig, skip={"lam", "seed"})
    sweep.add_argument("--lams", type=floats, default=None, help="comma-separated λ values")
    sweep.add_argument("--seeds", type=ints, default=None, help="comma-separated seeds (0)")
    sweep.add_argument(
        "--eval-episodes", type=non_negative_int, default=None, help="evaluate each run after it"
    )
    sweep.add_argument("--out", required=True, help="sweep folder (runs go to OUT/runs/)")
    sweep.add_argument(
        "--workers", type=positive_int, default=None, help="worker processes (all cores)"
    )
    add_executor_arguments(sweep)
    sweep.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    sweep.add_argument(
        "--strict-provenance",
        action="store_true",
        help="refuse finished runs made by another sadrl version or git commit (default: "
        "reuse them with a warning)",
    )
    _add_tensorboard_argument(sweep)
    sweep.set_defaults(func=_cmd_sweep)
