"""Sharks and Minnows arenas' state, batched: how arenas start and what the minnow observes.

Each arena draws its start from its own generator; :func:`redraw_arenas` resets arenas in
place (the VecEnv's auto-reset) and gives their first observations at once.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, NamedTuple, Protocol

import numpy as np

from sadrl.envs.sam_kernel import observe_into, observe_rows, param_vector
from sadrl.errors import InvalidParameterError

if TYPE_CHECKING:
    from sadrl.envs.sam_dynamics import SamParams

__all__ = [
    "OBS_SIZE",
    "Gap",
    "SamState",
    "UniformDraws",
    "draw_arenas",
    "initial_state",
    "observe",
    "put_arenas",
    "redraw_arenas",
    "reset_state",
    "start_observation",
]

OBS_SIZE = 12


class SamState(NamedTuple):
    """N arenas; every field's first axis is the arena."""

    minnow_xy: np.ndarray  # (N, 2) float64
    minnow_heading: np.ndarray  # (N,) float64, radians in [-pi, pi)
    shark_xy: np.ndarray  # (N, 2) float64
    shark_heading: np.ndarray  # (N,) float64
    shark_alive: np.ndarray  # (N,) bool; False once the shark hit a wall
    steps: np.ndarray  # (N,) int64, steps taken this episode
    done: np.ndarray  # (N,) bool; the arena's episode has ended (terminated or truncated)


def initial_state(minnow_y: np.ndarray, shark_y: np.ndarray, params: SamParams) -> SamState:
    """Arenas at their start: minnow at the left wall heading right, shark at the right, left."""
    n = len(minnow_y)
    minnow_xy = np.empty((n, 2))
    minnow_xy[:, 0] = params.spawn_margin
    minnow_xy[:, 1] = minnow_y
    shark_xy = np.empty((n, 2))
    shark_xy[:, 0] = params.arena_width - params.spawn_margin
    shark_xy[:, 1] = shark_y
    return SamState(
        minnow_xy=minnow_xy,
        minnow_heading=np.zeros(n),
        shark_xy=shark_xy,
        shark_heading=np.full(n, -math.pi),
        shark_alive=np.ones(n, dtype=bool),
        steps=np.zeros(n, dtype=np.int64),
        done=np.zeros(n, dtype=bool),
    )


def reset_state(
    rng: np.random.Generator | Sequence[np.random.Generator], n: int, params: SamParams
) -> SamState:
    """N fresh arenas with uniform random heights (minnow's, then shark's).

    ``rng`` is one generator for all arenas, or one generator per arena. Each arena
    draws its two heights in turn, so one generator with n = 1 and arena i's own
    generator give the same arena.
    """
    lo, hi = params.spawn_margin, params.arena_height - params.spawn_margin
    if isinstance(rng, np.random.Generator):
        heights = rng.uniform(lo, hi, size=(n, 2))
    else:
        if len(rng) != n:
            raise InvalidParameterError(f"need {n} generators, got {len(rng)}")
        heights = np.array([g.uniform(lo, hi, size=2) for g in rng]).reshape(n, 2)
    return initial_state(heights[:, 0], heights[:, 1], params)


class UniformDraws(Protocol):
    """Per-arena generators drawn for many arenas at once (e.g. ``ArenaStreams``)."""

    def uniforms(self, rows: np.ndarray, count: int) -> np.ndarray:
        """``count`` successive ``Generator.random()`` per arena of ``rows`` (count, k)."""
        ...


def draw_arenas(draws: UniformDraws, rows: np.ndarray, params: SamParams) -> SamState:
    """Fresh arenas ``rows``, each drawn from its own generator as :func:`reset_state`
    draws them: ``uniform(lo, hi, size=2)`` is ``lo + (hi - lo) * random()`` twice, the
    minnow's height, then the shark's."""
    lo, hi = params.spawn_margin, params.arena_height - params.spawn_margin
    heights = draws.uniforms(rows, 2)
    heights *= hi - lo
    heights += lo
    return initial_state(heights[0], heights[1], params)


def put_arenas(state: SamState, index: np.ndarray, fresh: SamState) -> None:
    """Overwrite arenas ``index`` of ``state`` with ``fresh``, in place (for auto-reset)."""
    for old, new in zip(state, fresh, strict=True):
        old[index] = new


class Gap(NamedTuple):
    """The shark - minnow gap of N arenas, as contiguous columns."""

    dx: np.ndarray
    dy: np.ndarray


def observe(state: SamState, params: SamParams, gap: Gap | None = None) -> np.ndarray:
    """(N, 12) float32 features, each in [-1, 1].

    Columns: minnow x, y, cos, sin; shark x, y, cos, sin; shark - minnow dx, dy;
    distance; distance to the goal wall. Positions map [0, W] x [0, H] to [-1, 1];
    dx, dy are divided by W and H; the distance maps [0, diagonal] to [-1, 1]; the
    goal distance maps W - x in [0, W] to [-1, 1]. All are clipped to [-1, 1] (a body
    can be just past a wall on its last step). An eliminated shark keeps the pose
    where it hit the wall, while dx = dy = 0 and distance = +1 (as far as possible).
    Computed by the compiled kernel :func:`~sadrl.envs.sam_kernel.observe_into` (each
    column in float64, rounded once to float32, then clipped); ``gap`` is accepted for
    the callers that computed it and not needed.
    """
    obs = np.empty((len(state.steps), OBS_SIZE), dtype=np.float32)
    observe_into(
        state.minnow_xy,
        state.minnow_heading,
        state.shark_xy,
        state.shark_heading,
        state.shark_alive,
        param_vector(params),
        obs,
    )
    return obs


def start_observation(params: SamParams) -> np.ndarray:
    """:func:`observe` of an arena at its start with both heights 0 (12,): its columns
    other than 1, 5, 9 and 10 are those of every start (see :func:`redraw_arenas`)."""
    return observe(initial_state(np.zeros(1), np.zeros(1), params), params)[0]


def redraw_arenas(
    draws: UniformDraws,
    state: SamState,
    rows: np.ndarray,
    params: SamParams,
    start_obs: np.ndarray | None = None,
) -> np.ndarray:
    """Arenas ``rows`` of ``state`` drawn afresh, in place, and their observations (k, 12):
    ``put_arenas(state, rows, fresh)`` and ``observe(fresh)`` of ``fresh =
    draw_arenas(draws, rows, params)``, without building ``fresh``.

    The observations are the kernel's (:func:`~sadrl.envs.sam_kernel.observe_rows`,
    :func:`observe`'s rule); ``start_obs``, the template the array code started from, is
    not needed. ``rows`` must be distinct.
    """
    lo, hi = params.spawn_margin, params.arena_height - params.spawn_margin
    heights = draws.uniforms(rows, 2)
    heights *= hi - lo
    heights += lo
    minnow_y, shark_y = heights
    minnow_x, shark_x = params.spawn_margin, params.arena_width - params.spawn_margin
    state.minnow_xy[rows, 0] = minnow_x
    state.minnow_xy[rows, 1] = minnow_y
    state.minnow_heading[rows] = 0.0
    state.shark_xy[rows, 0] = shark_x
    state.shark_xy[rows, 1] = shark_y
    state.shark_heading[rows] = -math.pi
    state.shark_alive[rows] = True
    state.steps[rows] = 0
    state.done[rows] = False

    obs = np.empty((len(rows), OBS_SIZE), dtype=np.float32)
    observe_rows(
        state.minnow_xy,
        state.minnow_heading,
        state.shark_xy,
        state.shark_heading,
        state.shark_alive,
        np.asarray(rows, dtype=np.int64),
        param_vector(params),
        obs,
    )
    return obs
