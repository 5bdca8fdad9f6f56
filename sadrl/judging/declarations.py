"""What an env declares to the judge, read from one documented place: the unwrapped
env's ``metadata``.

- ``metadata["sadrl_views"]``: ``{name: [columns] or None}``, the observation columns an
  opponent may see under each named view (None: the full observation);
  ``metadata["sadrl_default_view"]`` names the view opponents get by default. An env
  that declares nothing is judged on its full observation (view ``"full"``).
- ``metadata["sadrl_exploiter"]``: ``{"kwargs": {...}, "strength": {name: type}}``, the
  env keywords that switch on its exploiting (learning) opponent, and the keywords (in
  order, with their types) that set that opponent's strength.
- ``metadata["sadrl_recogniser"]``: ``"module:function"`` of a goal recogniser,
  called as ``function(obs, actions, episode, env)`` and returning a recognition curve
  (:data:`sadrl.adversaries.goal_recognition.CURVE_COLUMNS`).
- ``env.unwrapped.candidates``: the episode's candidate goals, sorted (None when it has
  none; also ``info["candidates"]`` at reset), with ``metadata["sadrl_goal_paths"]``,
  the ``"module:function"`` that turns the judge's recorded traces into
  :class:`~sadrl.adversaries.cost_difference.DecoyEpisode` s for the decoy-goal
  measures (:mod:`sadrl.judging.goals`).

Experiments and the judge read these instead of branching on env ids.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from sadrl.errors import InvalidParameterError, UnknownNameError

__all__ = [
    "FULL",
    "declared_metadata",
    "declared_views",
    "default_view",
    "exploiter",
    "goal_paths",
    "recogniser",
    "resolve_view",
    "strength_kwargs",
    "view_columns",
]

#: The view of the whole observation, which every env has.
FULL = "full"


def declared_metadata(env: gym.Env | str) -> dict[str, Any]:
    """The unwrapped env's metadata, from an env or a registered id (no env is built for
    an id: the entry point's class attribute is read)."""
    if isinstance(env, str):
        spec = gym.spec(env)
        entry = spec.entry_point
        if callable(entry):
            return dict(getattr(entry, "metadata", {}) or {})
        module, _, name = str(entry).partition(":")
        cls = getattr(importlib.import_module(module), name)
        return dict(getattr(cls, "metadata", {}) or {})
    return dict(getattr(env.unwrapped, "metadata", {}) or {})


def declared_views(env: gym.Env | str) -> dict[str, list[int] | None]:
    """Every view the env declares, ``"full"`` always among them."""
    views = dict(declared_metadata(env).get("sadrl_views") or {})
    views.setdefault(FULL, None)
    return {k: (None if v is None else [int(i) for i in v]) for k, v in views.items()}


def default_view(env: gym.Env | str) -> str:
    """The view opponents get unless told otherwise (``"full"`` if none is declared)."""
    name = declared_metadata(env).get("sadrl_default_view", FULL)
    if name not in declared_views(env):
        raise InvalidParameterError(f"the env's default view {name!r} is not among its views")
    return str(name)


def resolve_view(
    env: gym.Env | str, view: str | Sequence[int] | None, n_features: int
) -> tuple[str, list[int] | None]:
    """``(name, columns)`` of a view given by name, by a list of columns, or None (the
    env's default). Columns outside ``0..n_features-1`` or an unknown name are errors."""
    views = declared_views(env)
    if view is None:
        view = default_view(env)
    if isinstance(view, str):
        if view not in views:
            raise UnknownNameError(f"unknown view {view!r}; this env declares {sorted(views)}")
        return view, views[view]
    cols = [int(c) for c in view]
    if not cols or len(set(cols)) != len(cols) or not all(0 <= c < n_features for c in cols):
        raise InvalidParameterError(
            f"view columns must be distinct indices in 0..{n_features - 1}, got {list(view)}"
        )
    return "columns " + ",".join(str(c) for c in cols), cols


def view_columns(obs: np.ndarray, columns: list[int] | None) -> np.ndarray:
    """The columns of (N, d) observations a view keeps (all for None)."""
    obs = np.asarray(obs)
    return obs if columns is None else obs[:, columns]


def exploiter(env: gym.Env | str) -> dict[str, Any] | None:
    """The env's declared exploiting opponent (``kwargs``, ``strength``), or None."""
    value = declared_metadata(env).get("sadrl_exploiter")
    if value is None:
        return None
    return {"kwargs": dict(value["kwargs"]), "strength": dict(value.get("strength", {}))}


def strength_kwargs(env: gym.Env | str, level: Sequence[Any]) -> dict[str, Any]:
    """The env keywords of one exploiter strength: its declared knobs, in order, set to
    ``level`` (each converted by the type the env declares for it)."""
    found = exploiter(env)
    if found is None:
        raise InvalidParameterError("the env declares no exploiting opponent")
    knobs = found["strength"]
    if len(level) != len(knobs):
        raise InvalidParameterError(
            f"a strength is {len(knobs)} value(s) ({list(knobs)}), got {list(level)}"
        )
    return {name: kind(value) for (name, kind), value in zip(knobs.items(), level, strict=True)}


def _imported(env: gym.Env | str, key: str) -> Callable[..., Any] | None:
    target = declared_metadata(env).get(key)
    if target is None:
        return None
    module, _, name = str(target).partition(":")
    return getattr(importlib.import_module(module), name)


def recogniser(env: gym.Env | str) -> Callable[..., Any] | None:
    """The env's declared goal recogniser over its fixed goal cells (imported), or None."""
    return _imported(env, "sadrl_recogniser")


def goal_paths(env: gym.Env | str) -> Callable[..., Any] | None:
    """The env's declared decoder of recorded episodes into
    :class:`~sadrl.adversaries.cost_difference.DecoyEpisode` s, for an env with a
    candidate set per episode (``env.candidates``), or None."""
    return _imported(env, "sadrl_goal_paths")
