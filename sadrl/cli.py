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


def add_config_arguments(parser: argparse.ArgumentParser, cls: type, skip: set[str]) -> None:
    """Add a ``--field-name`` option for every field of dataclass ``cls``."""
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if f.name in skip:
            continue
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        parser.add_argument(
            "--" + f.name.replace("_", "-"),
            dest=f.name,
            type=_converter(hints[f.name]),
            default=default,
            help=f"{f.metadata.get('help', '')} (default: {default})",
        )


def config_from_args(cls: type, args: argparse.Namespace) -> Any:
    """Build dataclass ``cls`` from the parsed options added by :func:`add_config_arguments`."""
    names = {f.name for f in dataclasses.fields(cls)}
    return cls(**{k: v for k, v in vars(args).items() if k in names})


def _cmd_envs(args: argparse.Namespace) -> int:
    from gymnasium.envs.registration import registry

    from sadrl.envs import ENV_IDS
    from sadrl.surrogates import PRESETS

    print("environments:")
    for env_id in ENV_IDS:
        spec = registry[env_id]
        print(f"  {env_id:32s} max_episode_steps={spec.max_episode_steps}")
    print("surrogates:")
    for name, (description, _) in PRESETS.items():
        print(f"  {name:16s} {description}")
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    from sadrl.training import TrainConfig, train

    config = config_from_args(TrainConfig, args)
    out = train(config, args.out, progress_bar=not args.no_progress)
    print(f"run folder: {out}")
    return 0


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
    train.set_defaults(func=_cmd_train)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sadrl`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except SadrlError as err:
        print(f"sadrl: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("sadrl: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
