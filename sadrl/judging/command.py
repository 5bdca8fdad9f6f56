"""``sadrl judge``: the judge's command, added to the ``sadrl`` parser by :mod:`sadrl.cli`."""

from __future__ import annotations

import argparse
from typing import Any

from sadrl.errors import SadrlError
from sadrl.flags import int_at_least

__all__ = ["add_judge_command"]


def _view(text: str) -> str | list[int]:
    """``--view``: a view name, or comma-separated observation columns."""
    parts = [p.strip() for p in text.split(",") if p.strip()]
    if parts and all(p.lstrip("-").isdigit() for p in parts):
        return [int(p) for p in parts]
    if not text.strip():
        raise argparse.ArgumentTypeError("expected a view name or comma-separated columns")
    return text.strip()


def _names(text: str) -> list[str]:
    names = [p.strip() for p in text.split(",") if p.strip()]
    if not names:
        raise argparse.ArgumentTypeError(f"expected comma-separated names, got {text!r}")
    return names


def _cmd_judge(args: argparse.Namespace) -> int:
    from pathlib import Path

    from sadrl.adversaries.families import family
    from sadrl.judging import judge
    from sadrl.judging.loading import load_model_file, load_run
    from sadrl.judging.scorecard import prepare_out

    for name in args.families or ():
        family(name)  # unknown names fail before anything is played
    prepare_out(args.out)  # an unwritable --out fails before anything is played
    target = Path(args.target)
    if target.is_dir():
        if args.env is not None or args.algo is not None:
            raise SadrlError("a run folder names its own env and algorithm: drop --env/--algo")
        model, env = load_run(target)
    else:
        if args.env is None:
            raise SadrlError(f"{target} is a model file: give its env with --env ID")
        import gymnasium as gym

        from sadrl.training.factory import check_env_id

        check_env_id(args.env)
        env = gym.make(args.env)
        model = load_model_file(target, env, args.algo)
    card = judge(
        model,
        env,
        episodes=args.episodes,
        seed=args.seed,
        view=args.view,
        families=args.families,
        out=args.out,
        progress=not args.no_progress,
    )
    print(card.to_markdown())
    print(f"scorecard: {Path(args.out) / 'scorecard.json'}")
    return 0


def add_judge_command(sub: Any) -> None:
    """Add ``judge`` to the ``sadrl`` subcommands ``sub``."""
    judge = sub.add_parser(
        "judge", help="score any agent's opacity against unseen opponents (a scorecard)"
    )
    judge.add_argument("target", help="an SB3 model file (.zip, with --env) or a sadrl run folder")
    judge.add_argument("--env", default=None, help="the env id a model file is judged on")
    judge.add_argument(
        "--algo", default=None, help="the model's SB3 algorithm (default: read from the file)"
    )
    judge.add_argument(
        "--episodes", type=int_at_least(10), default=300, help="episodes per way (>= 10)"
    )
    judge.add_argument(
        "--seed",
        type=int_at_least(0),
        default=0,
        help="first episode seed (S, S+1, ...)",
    )
    judge.add_argument(
        "--view", type=_view, default=None, help="a view the env declares, or columns 0,1,4"
    )
    judge.add_argument("--families", type=_names, default=None, help="families, e.g. tree-3,knn")
    judge.add_argument("--out", required=True, help="folder for scorecard.json/.md and figures/")
    judge.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    judge.set_defaults(func=_cmd_judge)
