"""Sharks and Minnows' rules as one compiled kernel (numba) for N arenas, in place.

The single env runs it on one arena, the VecEnv on all of them: one loop over the
arenas, each step's arithmetic as scalar float64 operations in the order the array code
of :mod:`sadrl.envs.sam_dynamics` states them (no fused multiply-adds: numba compiles
without fast-math), so it gives the same bits. ``sin``, ``cos``, ``atan2`` and ``hypot``
are the C library's, as numpy's float64 loops are on this platform (the hash tests
of ``tests/envs/test_episode_hashes.py`` check the episodes bit for bit).

The parameters travel as one float64 vector (:func:`param_vector`), each constant
computed by the same Python expression as the array code used.
"""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

if TYPE_CHECKING:
    from sadrl.envs.sam_dynamics import SamParams

__all__ = [
    "OUT_COLUMNS",
    "advance_in_place",
    "controls_many",
    "dubins_many",
    "observe_into",
    "observe_rows",
    "param_vector",
    "pursuit_many",
    "wrap_many",
]

_PI = math.pi
_TWO_PI = 2 * math.pi
#: the columns of the kernel's per-arena results (N, 4)
OUT_COLUMNS = ("reward", "terminated", "truncated", "outcome")

# indices into the parameter vector
(
    P_DT,
    P_SPEED_SCALE,
    P_V_MIN,
    P_INV_TURN_RADIUS,
    P_SHARK_SPEED,
    P_SHARK_TURN,
    P_W,
    P_H,
    P_CAPTURE2,
    P_MAX_STEPS,
    P_REWARD_SCALE,
    P_LEAD,
    P_LEAD_DT,
    P_X_SCALE,
    P_Y_SCALE,
    P_DX_SCALE,
    P_DY_SCALE,
    P_DIST_SCALE,
    P_INV_DT,
    P_HALF_DT,
    P_HALF_LEAD_DT,
) = range(21)


@functools.lru_cache(maxsize=64)
def param_vector(params: SamParams) -> np.ndarray:
    """The kernel's constants of ``params`` (read-only), each by the array code's expression."""
    w, h = params.arena_width, params.arena_height
    lead_dt = params.shark_lead_steps * params.dt
    p = np.array(
        [
            params.dt,
            0.5 * (params.minnow_v_max - params.minnow_v_min),
            params.minnow_v_min,
            1.0 / params.minnow_turn_radius,
            params.shark_speed,
            params.shark_max_turn_rate,
            w,
            h,
            params.capture_radius**2,
            params.max_steps,
            params.dense_reward_scale / w,
            1.0 if params.shark_policy == "lead" else 0.0,
            lead_dt,
            2.0 / w,
            2.0 / h,
            1.0 / w,
            1.0 / h,
            2.0 / math.hypot(w, h),
            1.0 / params.dt,
            0.5 * params.dt,
            0.5 * lead_dt,
        ],
        dtype=np.float64,
    )
    p.flags.writeable = False
    return p


@njit(cache=True)
def wrap_shifted(a: float) -> float:
    """``remainder(a, 2 pi) - pi`` (numpy's remainder: ``fmod``, moved onto the sign of
    2 pi): the wrap of the angle ``a - pi`` to [-pi, pi). On [-2 pi, 4 pi) one exact
    correction of +-2 pi (Sterbenz), as numpy's remainder gives there."""
    if a >= 0.0 and a < _TWO_PI:
        return a - _PI
    if a >= -_TWO_PI and a < 0.0:
        return (a + _TWO_PI) - _PI
    if a >= _TWO_PI and a < 2 * _TWO_PI:
        return (a - _TWO_PI) - _PI
    mod = np.fmod(a, _TWO_PI)
    if mod != 0.0:
        if mod < 0.0:
            mod += _TWO_PI
    elif mod == 0.0:
        mod = 0.0  # +0.0, the sign of 2 pi
    return mod - _PI


@njit(cache=True)
def wrap_many(a: np.ndarray) -> np.ndarray:
    """:func:`wrap_shifted` of each of ``a`` (1-D float64), a new array."""
    out = np.empty_like(a)
    for i in range(len(a)):
        out[i] = wrap_shifted(a[i])
    return out


@njit(cache=True)
def controls(a0: float, a1: float, p: np.ndarray) -> tuple[float, float]:
    """A minnow's action (clipped to [-1, 1]) as its speed and turn rate."""
    a0 = -1.0 if a0 < -1.0 else (1.0 if a0 > 1.0 else a0)
    a1 = -1.0 if a1 < -1.0 else (1.0 if a1 > 1.0 else a1)
    speed = (a0 + 1.0) * p[P_SPEED_SCALE] + p[P_V_MIN]
    return speed, (a1 * speed) * p[P_INV_TURN_RADIUS]


@njit(cache=True)
def dubins(
    x: float, y: float, heading: float, speed: float, turn: float, dt: float, half_dt: float
) -> tuple[float, float, float]:
    """One exact Dubins arc of ``dt`` seconds (``half_dt`` = 0.5 * dt): the chord
    ``speed * dt * sinc(w dt / 2)`` along the mid-step heading."""
    half = turn * half_dt
    chord = math.sin(half)
    if half != 0.0:
        chord /= half
    else:
        chord = 1.0
    chord *= speed
    chord *= dt
    mid = heading + half
    nx = math.cos(mid) * chord + x
    ny = math.sin(mid) * chord + y
    mid += half
    mid += _PI
    return nx, ny, wrap_shifted(mid)


@njit(cache=True)
def pursuit(
    sx: float, sy: float, heading: float, tx: float, ty: float, limit: float, inv_dt: float
) -> float:
    """Pure pursuit's turn rate toward (tx, ty), clipped to +-``limit``."""
    bearing = math.atan2(ty - sy, tx - sx)
    bearing -= heading
    bearing += _PI
    error = wrap_shifted(bearing) * inv_dt
    if error < -limit:
        return -limit
    if error > limit:
        return limit
    return error


@njit(cache=True)
def advance_in_place(
    minnow_xy: np.ndarray,
    minnow_heading: np.ndarray,
    shark_xy: np.ndarray,
    shark_heading: np.ndarray,
    alive: np.ndarray,
    steps: np.ndarray,
    done: np.ndarray,
    actions: np.ndarray,
    target: np.ndarray,
    p: np.ndarray,
    out: np.ndarray,
    obs: np.ndarray,
) -> bool:
    """One step of every arena, in place (see :func:`~sadrl.envs.sam_dynamics.step_state`
    for the rules); ``target`` (N, 2) the sharks' aim points or
    (0, 2) (the minnows' positions, or the lead shark's own). Per arena ``out`` gets the
    reward, terminated, truncated and outcome (``out`` is flat, (4 N,): arena i's are
    items 4 i to 4 i + 3); ``actions`` is flat (2 N,): arena i's
    are items 2 i and 2 i + 1. ``obs`` (N, 12) gets the new observations (as
    :func:`observe_into`), or is (0, 12) for none. Returns False, changing nothing, when an
    action is not finite."""
    n = len(steps)
    for i in range(2 * n):
        if not math.isfinite(actions[i]):
            return False
    w, h = p[P_W], p[P_H]
    shark_speed = p[P_SHARK_SPEED]
    for i in range(n):
        if done[i]:  # left as it is, with zero reward
            out[4 * i] = out[4 * i + 1] = out[4 * i + 2] = out[4 * i + 3] = 0.0
            if len(obs):
                _observe_one(
                    minnow_xy, minnow_heading, shark_xy, shark_heading, alive, p, obs, i, i
                )
            continue
        mx, my, mh = minnow_xy[i, 0], minnow_xy[i, 1], minnow_heading[i]
        sx, sy, sh = shark_xy[i, 0], shark_xy[i, 1], shark_heading[i]
        if len(target):
            tx, ty = target[i, 0], target[i, 1]
        elif p[P_LEAD] != 0.0:  # a straight, full-speed minnow shark_lead_steps on
            speed, turn = controls(1.0, 0.0, p)
            tx, ty, _ = dubins(mx, my, mh, speed, turn, p[P_LEAD_DT], p[P_HALF_LEAD_DT])
        else:
            tx, ty = mx, my
        speed, turn = controls(np.float64(actions[2 * i]), np.float64(actions[2 * i + 1]), p)
        nmx, nmy, nmh = dubins(mx, my, mh, speed, turn, p[P_DT], p[P_HALF_DT])
        live = alive[i]
        if shark_speed > 0.0 and live:
            turn = pursuit(sx, sy, sh, tx, ty, p[P_SHARK_TURN], p[P_INV_DT])
            sx, sy, sh = dubins(sx, sy, sh, shark_speed, turn, p[P_DT], p[P_HALF_DT])
            live = not (sx < 0.0 or sx > w or sy < 0.0 or sy > h)
        in_y = nmy >= 0.0 and nmy <= h
        won = nmx >= w and in_y
        lost = nmx < 0.0 or not in_y
        dx, dy = sx - nmx, sy - nmy
        caught = (dx * dx + dy * dy) < p[P_CAPTURE2] and live and not won
        lost = lost or caught
        terminated = won or lost
        steps[i] += 1
        truncated = steps[i] >= p[P_MAX_STEPS] and not terminated
        outcome = (1.0 if won else 0.0) - (1.0 if lost else 0.0)
        reward = (0.0 if nmx < 0.0 else (w if nmx > w else nmx)) * p[P_REWARD_SCALE]
        minnow_xy[i, 0], minnow_xy[i, 1], minnow_heading[i] = nmx, nmy, nmh
        shark_xy[i, 0], shark_xy[i, 1], shark_heading[i] = sx, sy, sh
        alive[i] = live
        done[i] = terminated or truncated
        out[4 * i] = reward + outcome
        out[4 * i + 1] = terminated
        out[4 * i + 2] = truncated
        out[4 * i + 3] = outcome
        if len(obs):
            _observe_one(minnow_xy, minnow_heading, shark_xy, shark_heading, alive, p, obs, i, i)
    return True


@njit(cache=True)
def _clip1(v: np.float32) -> np.float32:
    if v < -1.0:
        return np.float32(-1.0)
    if v > 1.0:
        return np.float32(1.0)
    return v


@njit(cache=True, inline="always")
def _observe_one(
    minnow_xy: np.ndarray,
    minnow_heading: np.ndarray,
    shark_xy: np.ndarray,
    shark_heading: np.ndarray,
    alive: np.ndarray,
    p: np.ndarray,
    obs: np.ndarray,
    i: int,
    row: int,
) -> None:
    """Arena i's observation into ``obs[row]`` (see :func:`observe_into`)."""
    mx, my, sx, sy = minnow_xy[i, 0], minnow_xy[i, 1], shark_xy[i, 0], shark_xy[i, 1]
    x0 = np.float32(mx * p[P_X_SCALE] - 1.0)
    obs[row, 0] = _clip1(x0)
    obs[row, 1] = _clip1(np.float32(my * p[P_Y_SCALE] - 1.0))
    obs[row, 2] = _clip1(np.float32(math.cos(minnow_heading[i])))
    obs[row, 3] = _clip1(np.float32(math.sin(minnow_heading[i])))
    obs[row, 4] = _clip1(np.float32(sx * p[P_X_SCALE] - 1.0))
    obs[row, 5] = _clip1(np.float32(sy * p[P_Y_SCALE] - 1.0))
    obs[row, 6] = _clip1(np.float32(math.cos(shark_heading[i])))
    obs[row, 7] = _clip1(np.float32(math.sin(shark_heading[i])))
    obs[row, 11] = _clip1(-x0)
    if alive[i]:
        dx, dy = sx - mx, sy - my
        obs[row, 8] = _clip1(np.float32(dx * p[P_DX_SCALE]))
        obs[row, 9] = _clip1(np.float32(dy * p[P_DY_SCALE]))
        obs[row, 10] = _clip1(np.float32(math.hypot(dx, dy) * p[P_DIST_SCALE] - 1.0))
    else:
        obs[row, 8] = obs[row, 9] = np.float32(0.0)
        obs[row, 10] = np.float32(1.0)


@njit(cache=True)
def observe_into(
    minnow_xy: np.ndarray,
    minnow_heading: np.ndarray,
    shark_xy: np.ndarray,
    shark_heading: np.ndarray,
    alive: np.ndarray,
    p: np.ndarray,
    obs: np.ndarray,
) -> None:
    """Every arena's observation into ``obs`` (N, 12) float32 (see
    :func:`~sadrl.envs.sam_state.observe`): each feature in float64, rounded once to
    float32, then clipped to [-1, 1]."""
    for i in range(len(minnow_heading)):
        _observe_one(minnow_xy, minnow_heading, shark_xy, shark_heading, alive, p, obs, i, i)


@njit(cache=True)
def dubins_many(
    xy: np.ndarray,
    heading: np.ndarray,
    speed: np.ndarray,
    turn: np.ndarray,
    dt: float,
    new_xy: np.ndarray,
    new_heading: np.ndarray,
) -> None:
    """:func:`dubins` of each car (``speed`` and ``turn`` one per car) into the outputs."""
    half_dt = 0.5 * dt
    for i in range(len(heading)):
        new_xy[i, 0], new_xy[i, 1], new_heading[i] = dubins(
            xy[i, 0], xy[i, 1], heading[i], speed[i], turn[i], dt, half_dt
        )


@njit(cache=True)
def controls_many(actions: np.ndarray, p: np.ndarray, speed: np.ndarray, turn: np.ndarray) -> None:
    """:func:`controls` of each action (N, 2) into ``speed`` and ``turn``."""
    for i in range(len(speed)):
        speed[i], turn[i] = controls(actions[i, 0], actions[i, 1], p)


@njit(cache=True)
def pursuit_many(
    shark_xy: np.ndarray,
    heading: np.ndarray,
    target_xy: np.ndarray,
    limit: float,
    dt: float,
    out: np.ndarray,
) -> None:
    """:func:`pursuit` of each shark toward its target into ``out``."""
    inv_dt = 1.0 / dt
    for i in range(len(heading)):
        out[i] = pursuit(
            shark_xy[i, 0],
            shark_xy[i, 1],
            heading[i],
            target_xy[i, 0],
            target_xy[i, 1],
            limit,
            inv_dt,
        )


@njit(cache=True)
def observe_rows(
    minnow_xy: np.ndarray,
    minnow_heading: np.ndarray,
    shark_xy: np.ndarray,
    shark_heading: np.ndarray,
    alive: np.ndarray,
    rows: np.ndarray,
    p: np.ndarray,
    obs: np.ndarray,
) -> None:
    """The observations of arenas ``rows``, in that order, into ``obs`` (k, 12)."""
    for r in range(len(rows)):
        _observe_one(minnow_xy, minnow_heading, shark_xy, shark_heading, alive, p, obs, rows[r], r)
