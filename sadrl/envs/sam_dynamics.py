"""Sharks and Minnows as pure, batched array functions (no gym).

Every function works on N arenas at once, so the single env (N = 1) and the
batched VecEnv run exactly the same arithmetic. Only resets draw random numbers,
and each arena draws from its own generator: the randomness of arena i never
depends on how many other arenas run beside it.

Arena coordinates: x in [0, W] (the goal is the wall x = W), y in [0, H];
headings in radians, 0 pointing at the goal.

The arenas' state, their starts and the observation are in :mod:`sadrl.envs.sam_state`
(re-exported here); this module holds the parameters, the bodies' motion and the step.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass, fields

import numpy as np

from sadrl.envs.opponent import OPPONENT_MOVED
from sadrl.envs.sam_state import (
    OBS_SIZE,
    Gap,
    SamState,
    UniformDraws,
    draw_arenas,
    initial_state,
    observe,
    put_arenas,
    redraw_arenas,
    reset_state,
    start_observation,
)
from sadrl.errors import InvalidParameterError, UnknownNameError

__all__ = [
    "LEARNING_SHARKS",
    "OBS_SIZE",
    "SHARK_POLICIES",
    "Gap",
    "SamParams",
    "SamState",
    "UniformDraws",
    "action_to_controls",
    "advance",
    "draw_arenas",
    "dubins_step",
    "initial_state",
    "observe",
    "predicted_position",
    "pursuit_turn",
    "put_arenas",
    "redraw_arenas",
    "reset_state",
    "rolled_position",
    "start_observation",
    "step_state",
    "wrap_angle",
]

SHARK_POLICIES = ("pursuit", "stationary", "surrogate", "rollout", "lead")
#: The shark policies that learn the minnow across episodes (they need an ``opponent``).
LEARNING_SHARKS = ("surrogate", "rollout")


@dataclass(frozen=True)
class SamParams:
    """The arena, the two bodies and the reward; checked at construction."""

    arena_width: float = 50.0
    """W: arena size along x (the minnow runs from x = 0 towards the goal wall x = W)."""
    arena_height: float = 50.0
    """H: arena size along y."""
    dt: float = 0.1
    """Seconds per step (10 Hz, as in the paper)."""
    minnow_v_min: float = 0.5
    """Slowest minnow speed (action a0 = -1), per second; > 0, so a Dubins car."""
    minnow_v_max: float = 2.0
    """Fastest minnow speed (action a0 = +1), per second."""
    minnow_turn_radius: float = 2.0
    """Minimum turning radius r_min of the minnow: turn rate = a1 * v / r_min."""
    shark_turn_radius: float = 10.0
    """Minimum turning radius of the shark (larger = less agile than the minnow)."""
    shark_speed_fraction: float = 1.0
    """Shark speed as a fraction of minnow_v_max (curriculum: 0.25, 0.5, 1.0)."""
    shark_policy: str = "pursuit"
    """"pursuit" (turn toward the minnow each step), "stationary" (never moves),
    "surrogate" (learns the minnow; turns toward where it would be if it kept its
    predicted action, see the envs), "rollout" (learns the minnow; rolls its model forward
    step by step through the dynamics, see :func:`rolled_position`) or "lead" (no model:
    turns toward where a minnow going straight at full speed would be
    ``shark_lead_steps`` on; the control for the learning sharks)."""
    capture_radius: float = 4.0
    """The minnow is caught when closer than this to a live shark."""
    max_steps: int = 6000
    """Episode length limit (10 simulated minutes at 10 Hz); the outcome there is 0."""
    spawn_margin: float = 1.0
    """Spawn distance inside the left/right wall; heights are uniform in [margin, H - margin]."""
    dense_reward_scale: float = 1e-5
    """Per-step reward = scale * x / W; at most max_steps * scale (0.06) per episode."""
    shark_lead_steps: int = 20
    """The learning and lead sharks aim where they predict the minnow this many steps on."""

    def __post_init__(self) -> None:
        for name in ("arena_width", "arena_height", "dt", "minnow_v_min", "minnow_v_max"):
            _check_positive(name, getattr(self, name))
        for name in ("minnow_turn_radius", "shark_turn_radius", "capture_radius", "spawn_margin"):
            _check_positive(name, getattr(self, name))
        for name in ("shark_speed_fraction", "dense_reward_scale"):
            value = getattr(self, name)
            if not (_is_real(value) and math.isfinite(value) and value >= 0):
                raise InvalidParameterError(f"{name} must be a finite number >= 0, got {value!r}")
        if self.minnow_v_min > self.minnow_v_max:
            raise InvalidParameterError(
                f"minnow_v_min ({self.minnow_v_min}) must not exceed minnow_v_max "
                f"({self.minnow_v_max})"
            )
        if self.shark_policy not in SHARK_POLICIES:
            raise UnknownNameError(
                f"shark_policy must be one of {SHARK_POLICIES}, got {self.shark_policy!r}"
            )
        if isinstance(self.max_steps, bool) or not isinstance(self.max_steps, (int, np.integer)):
            raise InvalidParameterError(f"max_steps must be an int, got {self.max_steps!r}")
        if self.max_steps < 1:
            raise InvalidParameterError(f"max_steps must be >= 1, got {self.max_steps}")
        lead = self.shark_lead_steps
        if isinstance(lead, bool) or not isinstance(lead, (int, np.integer)) or lead < 1:
            raise InvalidParameterError(f"shark_lead_steps must be an int >= 1, got {lead!r}")
        if 2 * self.spawn_margin >= min(self.arena_width, self.arena_height):
            raise InvalidParameterError("spawn_margin must be less than half the arena size")
        if self.capture_radius >= self.arena_width - 2 * self.spawn_margin:
            raise InvalidParameterError(
                f"capture_radius ({self.capture_radius}) must be smaller than the spawn "
                f"distance between minnow and shark ({self.arena_width - 2 * self.spawn_margin})"
            )

    @classmethod
    def from_kwargs(cls, base: SamParams | None = None, **overrides: object) -> SamParams:
        """``base`` (default: the defaults) with ``overrides``; unknown names are an error."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(overrides) - known)
        moved = [k for k in unknown if k.startswith("opponent_")]
        if moved:
            raise InvalidParameterError(f"{moved}: {OPPONENT_MOVED}")
        if unknown:
            raise InvalidParameterError(
                f"unknown Sharks and Minnows parameter(s) {unknown}; known: {sorted(known)}"
            )
        values = {f.name: getattr(base, f.name) for f in fields(cls)} if base else {}
        values.update(overrides)
        return cls(**values)  # type: ignore[arg-type]

    @property
    def shark_speed(self) -> float:
        """Shark speed per second (0 for the stationary shark)."""
        if self.shark_policy == "stationary":
            return 0.0
        return self.shark_speed_fraction * self.minnow_v_max

    @property
    def shark_max_turn_rate(self) -> float:
        """The shark's turn limit in rad/s: its speed over its turning radius."""
        return self.shark_speed / self.shark_turn_radius


def _is_real(value: object) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _check_positive(name: str, value: object) -> None:
    if not (_is_real(value) and math.isfinite(value) and value > 0):
        raise InvalidParameterError(f"{name} must be a finite number > 0, got {value!r}")


_TWO_PI = 2 * math.pi


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angles mapped to [-pi, pi): ``remainder(angle + pi, 2 pi) - pi``.

    Computed without ``np.remainder`` (slow) while ``a = angle + pi`` lies in
    [-2 pi, 4 pi), where it has the same bits: numpy's remainder is ``fmod(a, b)`` plus
    ``b`` when that is negative, and ``fmod`` is ``a`` on [-b, b) and exactly ``a - b``
    on [b, 2 b) (Sterbenz). Other values (far off, inf, NaN) take ``np.remainder``.
    """
    return _wrap_shifted(np.add(angle, math.pi))


def _wrap_shifted(a: np.ndarray) -> np.ndarray:
    """:func:`wrap_angle` of the angles whose ``angle + pi`` is ``a`` (float64 arrays are
    overwritten with the result).

    Float64 arrays take one of two shortcuts with the general form's bits: all of ``a``
    in [0, 2 pi) is ``a - pi`` (the general form adds +-0.0 first, which changes no bit
    that survives subtracting pi); all in [-2 pi, 4 pi) adds one correction of -2 pi, 0
    or +2 pi (``a + -b`` is ``a - b`` exactly) where the general form subtracts one and
    adds another, at most one of them nonzero.
    """
    if type(a) is np.ndarray and a.dtype == np.float64 and a.size:
        lo = np.minimum.reduce(a, axis=None)
        hi = np.maximum.reduce(a, axis=None)
        if lo >= 0.0 and hi < _TWO_PI:
            a -= math.pi
            return a
        if lo >= -_TWO_PI and hi < 2 * _TWO_PI:
            # +1, 0 or -1 (bools as int8, cheaper to subtract and convert than as floats)
            shift = np.subtract((a < 0.0).view(np.int8), (a >= _TWO_PI).view(np.int8))
            turns = shift.astype(np.float64)
            turns *= _TWO_PI
            a += turns
            a -= math.pi
            return a
    out = a - (a >= _TWO_PI) * _TWO_PI
    out += (a < 0.0) * _TWO_PI
    if not (a.min(initial=0.0) >= -_TWO_PI and a.max(initial=0.0) < 2 * _TWO_PI):
        far = ~((a >= -_TWO_PI) & (a < 2 * _TWO_PI))
        out[far] = np.remainder(a[far], _TWO_PI)
    out -= math.pi
    return out


def dubins_step(
    xy: np.ndarray, heading: np.ndarray, speed: np.ndarray | float, turn_rate: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Move Dubins cars for ``dt`` at constant speed and turn rate, integrated exactly.

    Over the step the car follows an arc; its displacement is the arc's chord,
    ``speed * dt * sinc(w dt / 2)`` along the mid-step heading ``heading + w dt / 2``
    (a straight line when w = 0). Exact, so the turning radius is speed / w for any dt.
    """
    half = np.multiply(turn_rate, 0.5 * dt)
    chord = np.sin(half)
    if half.all():  # no zero turn (the common case), without the masked forms
        chord /= half
    else:
        nonzero = half != 0.0
        np.divide(chord, half, out=chord, where=nonzero)
        chord[~nonzero] = 1.0
    chord *= speed
    chord *= dt
    mid = np.add(heading, half)
    new_xy = np.empty_like(xy)
    arm = np.cos(mid)
    np.multiply(arm, chord, out=new_xy[:, 0])
    np.sin(mid, out=arm)
    np.multiply(arm, chord, out=new_xy[:, 1])
    new_xy += xy
    mid += half
    mid += math.pi
    return new_xy, _wrap_shifted(mid)


def action_to_controls(actions: np.ndarray, params: SamParams) -> tuple[np.ndarray, np.ndarray]:
    """(N, 2) actions in [-1, 1] (clipped) to minnow speed and turn rate (rad/s, + = left)."""
    a = np.clip(actions, -1.0, 1.0)
    speed = np.add(a[:, 0], 1.0)
    speed *= 0.5 * (params.minnow_v_max - params.minnow_v_min)
    speed += params.minnow_v_min
    turn_rate = np.multiply(a[:, 1], speed)
    turn_rate *= 1.0 / params.minnow_turn_radius
    return speed, turn_rate


def pursuit_turn(
    shark_xy: np.ndarray,
    shark_heading: np.ndarray,
    target_xy: np.ndarray,
    max_turn_rate: float,
    dt: float,
) -> np.ndarray:
    """Pure pursuit: the turn rate that points the shark at the target after ``dt``, clipped
    to ``max_turn_rate`` (so a far-off bearing gets the largest allowed turn)."""
    dy = np.subtract(target_xy[:, 1], shark_xy[:, 1])  # contiguous, for arctan2's fast loop
    dx = np.subtract(target_xy[:, 0], shark_xy[:, 0])
    bearing = np.arctan2(dy, dx)
    bearing -= shark_heading
    bearing += math.pi
    error = _wrap_shifted(bearing)
    error *= 1.0 / dt
    return np.clip(error, -max_turn_rate, max_turn_rate, out=error)


def predicted_position(
    state: SamState, actions: np.ndarray, params: SamParams, steps: int
) -> np.ndarray:
    """Where each minnow will be after ``steps`` steps if it keeps playing ``actions``
    (N, 2): one exact Dubins arc of ``steps * dt`` seconds."""
    speed, turn = action_to_controls(np.asarray(actions, dtype=np.float64), params)
    xy, _ = dubins_step(state.minnow_xy, state.minnow_heading, speed, turn, steps * params.dt)
    return xy


def rolled_position(
    state: SamState,
    policy: Callable[[np.ndarray], np.ndarray],
    params: SamParams,
    steps: int,
) -> np.ndarray:
    """Where each minnow will be after ``steps`` steps if it plays ``policy`` (observations
    (N, 12) -> actions (N, 2)) at every step in turn, the shark pursuing it meanwhile.

    A multi-step model rollout through the dynamics: each step the policy sees the
    observation of the rolled state, the minnow moves by its action and the shark (if it
    moves) by pure pursuit; walls, capture and the goal are ignored over the rollout.
    With a policy that always plays one action it equals :func:`predicted_position`.
    """
    s = state
    for _ in range(int(steps)):
        actions = np.asarray(policy(observe(s, params)), dtype=np.float64).reshape(-1, 2)
        speed, turn = action_to_controls(actions, params)
        minnow_xy, minnow_heading = dubins_step(
            s.minnow_xy, s.minnow_heading, speed, turn, params.dt
        )
        shark_xy, shark_heading = s.shark_xy, s.shark_heading
        if params.shark_speed > 0.0:
            shark_turn = pursuit_turn(
                s.shark_xy, s.shark_heading, s.minnow_xy, params.shark_max_turn_rate, params.dt
            )
            shark_xy, shark_heading = dubins_step(
                s.shark_xy, s.shark_heading, params.shark_speed, shark_turn, params.dt
            )
            frozen = ~s.shark_alive
            shark_xy[frozen], shark_heading[frozen] = s.shark_xy[frozen], s.shark_heading[frozen]
        s = s._replace(
            minnow_xy=minnow_xy,
            minnow_heading=minnow_heading,
            shark_xy=shark_xy,
            shark_heading=shark_heading,
        )
    return s.minnow_xy


def _outside(xy: np.ndarray, params: SamParams) -> np.ndarray:
    x, y = xy[:, 0], xy[:, 1]
    return (x < 0.0) | (x > params.arena_width) | (y < 0.0) | (y > params.arena_height)


def _all_inside(xy: np.ndarray, params: SamParams) -> bool:
    """True only when no point of ``xy`` is :func:`_outside` (two reductions instead of
    the per-point test; False says nothing, e.g. NaN or a point between H and W)."""
    if not xy.size:
        return True
    lo, hi = np.minimum.reduce(xy, axis=None), np.maximum.reduce(xy, axis=None)
    return bool(lo >= 0.0 and hi <= min(params.arena_width, params.arena_height))


def step_state(
    state: SamState,
    actions: np.ndarray,
    params: SamParams,
    shark_target: np.ndarray | None = None,
) -> tuple[SamState, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One simultaneous step of all arenas: ``(state, reward, terminated, truncated, outcome)``.

    Rules, in order: both move (the shark steering toward the minnow's position at the
    start of the step); a live shark outside the arena is eliminated and stops; a
    minnow past the goal wall (x >= W, inside the y range) wins (+1) — even if the
    shark is near; a minnow outside any other wall dies (-1); a minnow closer than
    ``capture_radius`` to a live shark is caught (-1); at ``max_steps`` the episode is
    truncated with outcome 0. ``reward`` = ``dense_reward_scale * x / W`` plus the
    outcome on the final step. Arenas already done are left unchanged with zero reward.
    Actions must be finite (the shells check); they are clipped to [-1, 1].
    ``shark_target`` (N, 2), when given, is the point each shark steers toward instead
    of the minnow's position (the learning shark's prediction); the ``"lead"`` shark
    computes its own (a straight, full-speed minnow ``shark_lead_steps`` ahead).
    """
    return advance(state, actions, params, shark_target)[:5]


def advance(
    state: SamState,
    actions: np.ndarray,
    params: SamParams,
    shark_target: np.ndarray | None = None,
) -> tuple[SamState, np.ndarray, np.ndarray, np.ndarray, np.ndarray, Gap | None]:
    """:func:`step_state`, and the new state's shark - minnow gap for :func:`observe`
    (None when arenas already done were put back, whose gap it does not hold)."""
    if shark_target is None and params.shark_policy == "lead":
        straight = np.broadcast_to(np.array([1.0, 0.0]), state.minnow_xy.shape)
        shark_target = predicted_position(state, straight, params, params.shark_lead_steps)
    speed, turn = action_to_controls(actions, params)
    minnow_xy, minnow_heading = dubins_step(
        state.minnow_xy, state.minnow_heading, speed, turn, params.dt
    )
    shark_alive = state.shark_alive.copy()
    if params.shark_speed > 0.0:
        shark_turn = pursuit_turn(
            state.shark_xy,
            state.shark_heading,
            state.minnow_xy if shark_target is None else shark_target,
            params.shark_max_turn_rate,
            params.dt,
        )
        shark_xy, shark_heading = dubins_step(
            state.shark_xy, state.shark_heading, params.shark_speed, shark_turn, params.dt
        )
        # An eliminated shark stays where it hit the wall.
        if not shark_alive.all():
            frozen = ~shark_alive
            shark_xy[frozen] = state.shark_xy[frozen]
            shark_heading[frozen] = state.shark_heading[frozen]
            shark_alive &= ~_outside(shark_xy, params)
        elif not _all_inside(shark_xy, params):
            shark_alive &= ~_outside(shark_xy, params)
    else:
        shark_xy, shark_heading = state.shark_xy.copy(), state.shark_heading.copy()

    x, y = minnow_xy[:, 0], minnow_xy[:, 1]
    in_y = y >= 0.0
    in_y &= y <= params.arena_height
    won = x >= params.arena_width
    won &= in_y
    lost = x < 0.0  # hitting a wall excludes a win: that needs x >= W > 0 inside the y range
    lost |= np.logical_not(in_y, out=in_y)
    # the gap's columns as contiguous arrays (hypot's fast loop needs them); its squared
    # length as the sum of the two squares, what einsum("ij,ij->i") gives
    gap = Gap(np.subtract(shark_xy[:, 0], x), np.subtract(shark_xy[:, 1], y))
    dist2 = np.multiply(gap.dx, gap.dx)
    dist2 += np.multiply(gap.dy, gap.dy)
    caught = dist2 < params.capture_radius**2
    caught &= shark_alive
    caught &= ~won
    lost |= caught
    terminated = won | lost
    steps = state.steps + 1
    truncated = steps >= params.max_steps
    if truncated.any():
        truncated &= ~terminated
    outcome = np.subtract(won.view(np.int8), lost.view(np.int8)).astype(np.float64)

    reward = np.clip(x, 0.0, params.arena_width)
    reward *= params.dense_reward_scale / params.arena_width
    reward += outcome
    done = terminated | truncated
    new = SamState(minnow_xy, minnow_heading, shark_xy, shark_heading, shark_alive, steps, done)
    if state.done.any():
        old = state.done
        put_arenas(new, old, SamState(*(field[old] for field in state)))
        for arr, value in ((reward, 0.0), (terminated, False), (truncated, False), (outcome, 0.0)):
            arr[old] = value
        return new, reward, terminated, truncated, outcome, None
    return new, reward, terminated, truncated, outcome, gap
