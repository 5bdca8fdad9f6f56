"""Command-line flags of the ``sadrl`` commands: the argument types they share, and a
dataclass config's fields as flags and a ``--config`` file (TOML or JSON)."""

from __future__ import annotations

import argparse
import dataclasses
import json
import types
import typing
from collections.abc import Callable, Sequence
from typing import Any

__all__ = [
    "add_config_arguments",
    "add_executor_arguments",
    "config_from_args",
    "floats",
    "int_at_least",
    "ints",
    "json_dict",
    "non_negative_int",
    "positive_int",
    "read_config_file",
    "repeated",
]


def json_dict(text: str) -> dict[str, Any]:
    """An argparse ``type``: a JSON object."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as err:
        raise argparse.ArgumentTypeError(f"not valid JSON: {err.msg}") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError("expected a JSON object")
    return value


def repeated(values: Sequence[Any]) -> Any | None:
    """The first value of ``values`` that an earlier one equals (``0`` and ``0.0``
    included), or None: a grid that lists a value twice would build one run twice."""
    seen: list[Any] = []
    for value in values:
        if value in seen:
            return value
        seen.append(value)
    return None


def _distinct(values: list[Any], text: str) -> list[Any]:
    twice = repeated(values)
    if twice is not None:
        raise argparse.ArgumentTypeError(f"{twice} twice in {text!r}: give each value once")
    return values


def _listed(text: str, convert: Callable[[str], Any], what: str) -> list[Any]:
    """Comma-separated ``what`` (at least one, none twice), each read by ``convert``."""
    try:
        values = [convert(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated {what}s, got {text!r}"
        ) from None
    if not values:
        raise argparse.ArgumentTypeError(f"expected at least one {what}, got {text!r}")
    return _distinct(values, text)


def floats(text: str) -> list[float]:
    """An argparse ``type``: comma-separated numbers (at least one, none twice)."""
    return _listed(text, float, "number")


def ints(text: str) -> list[int]:
    """An argparse ``type``: comma-separated integers (at least one, none twice)."""
    return _listed(text, int, "integer")


def int_at_least(minimum: int) -> Callable[[str], int]:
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


positive_int = int_at_least(1)
non_negative_int = int_at_least(0)


def add_executor_arguments(parser: argparse.ArgumentParser) -> None:
    """``--executor`` and ``--executor-opt``: where a sweep's or a reproduction's runs execute."""
    from sadrl.runtime.executors import available_executors

    parser.add_argument(
        "--executor",
        default="local",
        choices=sorted(available_executors()),
        help="where runs execute: local processes (default), slurm (submitit), ray",
    )
    parser.add_argument(
        "--executor-opt",
        type=json_dict,
        default=None,
        help='executor options as JSON, e.g. \'{"partition": "cpu", "time": 120}\' (slurm) '
        'or \'{"address": "auto"}\' (ray)',
    )


def _converter(hint: Any) -> Callable[[str], Any]:
    """The argparse ``type`` for a field annotation (``X | None`` converts like ``X``)."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        hint = next(a for a in typing.get_args(hint) if a is not type(None))
    if hint is dict or typing.get_origin(hint) is dict:
        return json_dict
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
