"""The ``sadrl`` command line.

Every user mistake ends with one line on stderr (``sadrl: error: ...``) and exit code
2, never a traceback. Subcommand flags are generated from the dataclass configs, so
a config's field help is the CLI help.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import types
import typing
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

from sadrl.errors import SadrlError

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit code 2)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"sadrl: error: {message}\n")


def _json_dict(text: str) -> dict[str, Any]:
    try:
        value = json.loads(text)
    except json.JSONDecodeError as err:
        raise argparse.ArgumentTypeError(f"not valid JSON: {err.msg}") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError("expected a JSON object")
    return value


def _converter(hint: Any) -> Callable[[str], Any]:
    """The argparse ``type`` for a field annotation (``X | None`` converts like ``X``)."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        hint = next(a for a in typing.get_args(hint) if a is not type(None))
    if hint is dict or typing.get_origin(hint) is dict:
        return _json_dict
    return hint


def _flag_fields(cls: type) -> list[dataclasses.Field[Any]]:
    """The settings of dataclass ``cls`` a user gives (``cls.flag_fields()`` where it
    nests other configs, e.g. ``TrainConfig``'s deception options)."""
    flat = getattr(cls, "flag_fields", None)
    return list(flat()) if flat is not None else list(dataclasses.fields(cls))


def _hints(cls: type) -> dict[str, Any]:
    """Each flag field's type; a surrogate given on the command line is a preset name."""
    from sadrl.deception import DeceptionConfig

    hints = typing.get_type_hints(DeceptionConfig) | typing.get_type_hints(cls)
    hints["surrogate"] = str | None
    hints["reward"] = str
    return hints


def add_config_arguments(parser: argparse.ArgumentParser, cls: type, skip: set[str]) -> None:
    """Add a ``--field-name`` option for every field of dataclass ``cls``, and
    ``--config FILE``. Options left out are absent from the parsed namespace (their
    defaults come from the file, then from ``cls``), so a flag overrides the file."""
    hints, defaults = _hints(cls), cls()
    parser.add_argument(
        "--config",
        default=None,
        help="a TOML or JSON file of the same fields as these flags (flags override it)",
    )
    for f in _flag_fields(cls):
        if f.name in skip:
            continue
        default = getattr(defaults, f.name)
        if hints[f.name] is bool:
            parser.add_argument(
                "--" + f.name.replace("_", "-"),
                dest=f.name,
                action=argparse.BooleanOptionalAction,
                default=argparse.SUPPRESS,
                help=f.metadata.get("help", "") + f" (default: {default})",
            )
            continue
        parser.add_argument(
            "--" + f.name.replace("_", "-"),
            dest=f.name,
            type=_converter(hints[f.name]),
            default=argparse.SUPPRESS,
            help=f.metadata.get("help", "") + ("" if default is None else f" (default: {default})"),
        )


def read_config_file(path: str) -> dict[str, Any]:
    """The fields of a ``--config`` file: a TOML table or a JSON object (keys may be
    written with dashes, as the flags are)."""
    from pathlib import Path

    from sadrl.errors import CorruptFileError, InvalidParameterError

    file = Path(path)
    if not file.is_file():
        raise InvalidParameterError(f"config file {path} does not exist")
    text = file.read_text(encoding="utf-8")
    if file.suffix == ".json":
        parse_error: type[Exception] = json.JSONDecodeError
        loads: Callable[[str], Any] = json.loads
    else:
        try:
            import tomllib
        except ModuleNotFoundError:  # Python 3.10
            try:
                import tomli as tomllib  # type: ignore[no-redef]
            except ModuleNotFoundError:
                raise InvalidParameterError(
                    "a TOML --config needs Python 3.11 or the tomli package; or use JSON"
                ) from None
        parse_error, loads = tomllib.TOMLDecodeError, tomllib.loads
    try:
        data = loads(text)
    except (json.JSONDecodeError, parse_error) as err:
        kind = "JSON" if file.suffix == ".json" else "TOML"
        raise CorruptFileError(f"config file {path} is not valid {kind}: {err}") from None
    if not isinstance(data, dict):
        raise CorruptFileError(f"config file {path} must hold a table of fields")
    return {str(k).replace("-", "_"): v for k, v in data.items()}


def config_from_args(cls: type, args: argparse.Namespace, extra: Sequence[str] = ()) -> Any:
    """Build dataclass ``cls`` from ``--config`` (if given) and the flags given, flags
    winning; ``extra`` names other keys the file may hold (e.g. a sweep's ``lams``),
    which are put on ``args`` unless a flag set them. Unknown keys are an error."""
    from sadrl.errors import InvalidParameterError

    names = {f.name for f in _flag_fields(cls)}
    values: dict[str, Any] = {}
    if getattr(args, "config", None):
        data = read_config_file(args.config)
        unknown = set(data) - names - set(extra)
        if unknown:
            raise InvalidParameterError(
                f"config file {args.config} has unknown fields: {sorted(unknown)}"
            )
        for key in extra:
            if key in data and getattr(args, key, None) is None:
                setattr(args, key, data[key])
        values = {k: v for k, v in data.items() if k in names}
    values |= {k: v for k, v in vars(args).items() if k in names}
    from_flat = getattr(cls, "from_flat", None)  # flat settings (TrainConfig's options)
    return from_flat(**values) if from_flat is not None else cls(**values)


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


def _cmd_train(args: argparse.Namespace) -> int:
    from sadrl.training import TrainConfig, train

    config = config_from_args(TrainConfig, args)
    out = train(config, args.out, progress_bar=not args.no_progress, tensorboard=args.tensorboard)
    print(f"run folder: {out}")
    return 0


def _floats(text: str) -> list[float]:
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated numbers, got {text!r}"
        ) from None
    if not values:
        raise argparse.ArgumentTypeError(f"expected at least one number, got {text!r}")
    return values


def _ints(text: str) -> list[int]:
    try:
        values = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated integers, got {text!r}"
        ) from None
    if not values:
        raise argparse.ArgumentTypeError(f"expected at least one integer, got {text!r}")
    return values


def _int_at_least(minimum: int) -> Callable[[str], int]:
    """An argparse ``type``: an integer of at least ``minimum``."""

    def convert(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {value}")
        return value

    return convert


_positive_int = _int_at_least(1)
_non_negative_int = _int_at_least(0)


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
    return [kind(v) for v in values]


def _cmd_sweep(args: argparse.Namespace) -> int:
    from sadrl.errors import InvalidParameterError
    from sadrl.runtime.executors import make_executor
    from sadrl.runtime.sweep import grid, run_sweep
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
    result = run_sweep(
        configs,
        args.out,
        eval_episodes=episodes,
        executor=make_executor(args.workers, args.executor, args.executor_opt),
        progress=not args.no_progress,
        tensorboard=args.tensorboard,
    )
    print(
        f"sweep: {len(result.completed)} run(s) done, {len(result.skipped)} already finished, "
        f"{len(result.elsewhere)} being built by another process, "
        f"{len(result.failed)} failed ({result.seconds:.0f} s)"
    )
    for name, error in result.failed.items():
        print(f"sadrl: error: run {name} failed: {error.splitlines()[0]}", file=sys.stderr)
    return 1 if result.failed else 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from sadrl.analysis import find_runs
    from sadrl.runtime.evaluation import evaluate_run

    runs = [run for root in args.runs for run in find_runs(root)]
    if not runs:
        raise SadrlError(f"no finished run folders under {', '.join(args.runs)}")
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
        for run in runs:
            table = evaluate_adversaries(
                run, args.episodes, deterministic=not args.stochastic, families=names
            )
            print(f"{run.name}  ({run / ADVERSARY_FILE})")
            print(table.drop(columns="seconds").to_string(index=False, float_format="%.3f"))
        return 0
    for run in runs:
        print(f"evaluated: {evaluate_run(run, args.episodes, deterministic=not args.stochastic)}")
    return 0


def _cmd_analyze_entropy(args: argparse.Namespace) -> int:
    from pathlib import Path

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

    if args.experiment in DEPRECATED:
        new = DEPRECATED[args.experiment]
        print(
            f"sadrl: note: '{args.experiment}' is now '{new}' (sadrl reproduce {new}); the old "
            "name goes in the next release",
            file=sys.stderr,
        )
    report = reproduce(
        args.experiment,
        args.preset,
        args.out,
        workers=args.workers,
        progress=not args.no_progress,
        executor=args.executor,
        executor_options=args.executor_opt,
    )
    print(f"report: {report}")
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from pathlib import Path

    from sadrl.errors import CorruptFileError
    from sadrl.reproduce import experiment, missing_runs
    from sadrl.runtime.storage import read_json

    out = Path(args.out)
    meta_path = out / "reproduce.json"
    if not meta_path.is_file():
        raise SadrlError(f"{args.out} is not a reproduction folder (no reproduce.json)")
    meta = read_json(meta_path)
    if not isinstance(meta, dict) or not {"experiment", "preset", "invocations"} <= set(meta):
        raise CorruptFileError(f"{meta_path} is not a reproduction record")
    exp = experiment(meta["experiment"])
    preset = exp.presets[meta["preset"]]
    missing = missing_runs(exp, out, preset)
    if missing and not args.allow_incomplete:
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
    # the wall time stays that of the reproduce invocations: rewriting a report is not one
    report = exp.write_report(out, preset, seconds, command)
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


def _add_tensorboard_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--tensorboard",
        metavar="DIR",
        default=None,
        help="write TensorBoard events live to DIR/<run name>/ (needs sadrl[tensorboard])",
    )


def _add_executor_arguments(parser: argparse.ArgumentParser) -> None:
    from sadrl.runtime.executors import available_executors

    parser.add_argument(
        "--executor",
        default="local",
        choices=sorted(available_executors()),
        help="where runs execute: local processes (default), slurm (submitit), ray",
    )
    parser.add_argument(
        "--executor-opt",
        type=_json_dict,
        default=None,
        help='executor options as JSON, e.g. \'{"partition": "cpu", "time": 120}\' (slurm) '
        'or \'{"address": "auto"}\' (ray)',
    )


def build_parser() -> argparse.ArgumentParser:
    """The ``sadrl`` argument parser with all subcommands."""
    from sadrl.training.config import TrainConfig

    parser = _Parser(
        prog="sadrl",
        description="Surrogate-Augmented Deception in RL: train agents that are hard to model.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    envs = sub.add_parser("envs", help="list sadrl environments and surrogate presets")
    envs.set_defaults(func=_cmd_envs)

    train = sub.add_parser("train", help="train one agent through the SAD-RL wrapper")
    add_config_arguments(train, TrainConfig, skip=set())
    train.add_argument("--out", required=True, help="run folder to create (must not exist)")
    train.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    _add_tensorboard_argument(train)
    train.set_defaults(func=_cmd_train)

    sweep = sub.add_parser("sweep", help="train a grid of λ x seed runs on local workers")
    add_config_arguments(sweep, TrainConfig, skip={"lam", "seed"})
    sweep.add_argument("--lams", type=_floats, default=None, help="comma-separated λ values")
    sweep.add_argument("--seeds", type=_ints, default=None, help="comma-separated seeds (0)")
    sweep.add_argument(
        "--eval-episodes", type=_non_negative_int, default=None, help="evaluate each run after it"
    )
    sweep.add_argument("--out", required=True, help="sweep folder (runs go to OUT/runs/)")
    sweep.add_argument(
        "--workers", type=_positive_int, default=None, help="worker processes (all cores)"
    )
    _add_executor_arguments(sweep)
    sweep.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    _add_tensorboard_argument(sweep)
    sweep.set_defaults(func=_cmd_sweep)

    evaluate = sub.add_parser("evaluate", help="evaluate finished runs on common episodes")
    evaluate.add_argument("runs", nargs="+", help="run folders or folders holding them")
    evaluate.add_argument(
        "--episodes", type=_positive_int, default=100, help="episodes per model (>= 1)"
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

    add_judge_command(sub, _int_at_least)

    analyze = sub.add_parser("analyze", help="statistics over finished runs")
    analyses = analyze.add_subparsers(dest="analysis", required=True, parser_class=_Parser)
    entropy = analyses.add_parser("entropy", help="entropy vs deception correlations (§4.3)")
    entropy.add_argument("runs", help="a folder holding run folders with evaluations")
    entropy.add_argument(
        "--entropy", default="action_entropy", choices=["action_entropy", "policy_entropy"]
    )
    entropy.add_argument(
        "--bootstrap", type=_positive_int, default=1000, help="bootstrap resamples (>= 1)"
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
        "--workers", type=_positive_int, default=None, help="worker processes (all cores)"
    )
    _add_executor_arguments(repro)
    repro.add_argument("--no-progress", action="store_true", help="hide the progress bar")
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
