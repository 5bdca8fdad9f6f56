"""Sharks and Minnows as batched functions (no gym).

Every function works on N arenas at once, so the single env (N = 1) and the
batched VecEnv run exactly the same arithmetic: the rules are the compiled kernel of
:mod:`sadrl.envs.sam_kernel`, which these functions call. Only resets draw random numbers,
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
from sadrl.envs.sam_kernel import (
    advance_in_place,
    controls_many,
    dubins_many,
    param_vector,
    pursuit_many,
    wrap_many,
)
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
from sadrl.errors import InvalidActionError, InvalidParameterError, UnknownNameError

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
    "advance_state",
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
    """Angles mapped to [-pi, pi): ``remainder(angle + pi, 2 pi) - pi`` (numpy's
    remainder), by the kernel's scalar rule (:func:`~sadrl.envs.sam_kernel.wrap_shifted`)."""
    a = np.add(angle, math.pi, dtype=np.float64)
    return wrap_many(a.reshape(-1)).reshape(a.shape)


def dubins_step(
    xy: np.ndarray, heading: np.ndarray, speed: np.ndarray | float, turn_rate: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Move Dubins cars for ``dt`` at constant speed and turn rate, integrated exactly.

    Over the step the car follows an arc; its displacement is the arc's chord,
    ``speed * dt * sinc(w dt / 2)`` along the mid-step heading ``heading + w dt / 2``
    (a straight line when w = 0). Exact, so the turning radius is speed / w for any dt.
    The kernel's rule (:func:`~sadrl.envs.sam_kernel.dubins`), car by car.
    """
    xy = np.asarray(xy, dtype=np.float64)
    heading = np.asarray(heading, dtype=np.float64)
    n = len(heading)
    speed = np.ascontiguousarray(np.broadcast_to(np.asarray(speed, dtype=np.float64), (n,)))
    turn = np.ascontiguousarray(np.broadcast_to(np.asarray(turn_rate, dtype=np.float64), (n,)))
    new_xy, new_heading = np.empty((n, 2)), np.empty(n)
    dubins_many(xy, heading, speed, turn, float(dt), new_xy, new_heading)
    return new_xy, new_heading


def action_to_controls(actions: np.ndarray, params: SamParams) -> tuple[np.ndarray, np.ndarray]:
    """(N, 2) actions in [-1, 1] (clipped) to minnow speed and turn rate (rad/s, + = left),
    by the kernel's rule (:func:`~sadrl.envs.sam_kernel.controls`)."""
    a = np.asarray(actions, dtype=np.float64).reshape(-1, 2)
    speed, turn = np.empty(len(a)), np.empty(len(a))
    controls_many(a, param_vector(params), speed, turn)
    return speed, turn


def pursuit_turn(
    shark_xy: np.ndarray,
    shark_heading: np.ndarray,
    target_xy: np.ndarray,
    max_turn_rate: float,
    dt: float,
) -> np.ndarray:
    """Pure pursuit: the turn rate that points the shark at the target after ``dt``, clipped
    to ``max_turn_rate`` (so a far-off bearing gets the largest allowed turn); the kernel's
    rule (:func:`~sadrl.envs.sam_kernel.pursuit`), shark by shark."""
    heading = np.asarray(shark_heading, dtype=np.float64)
    out = np.empty(len(heading))
    pursuit_many(
        np.asarray(shark_xy, dtype=np.float64),
        heading,
        np.asarray(target_xy, dtype=np.float64),
        float(max_turn_rate),
        float(dt),
        out,
    )
    return out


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
    """:func:`step_state` (the state given is left as it was), and None where the array
    code gave the new state's gap (:func:`observe` computes it in its kernel)."""
    new = SamState(*(field.copy() for field in state))
    out = advance_state(new, actions, params, shark_target)
    reward = out[:, 0].copy()
    terminated, truncated = out[:, 1] != 0.0, out[:, 2] != 0.0
    return new, reward, terminated, truncated, out[:, 3].copy(), None


_NO_TARGET = np.empty((0, 2), dtype=np.float64)
_NO_OBS = np.empty((0, OBS_SIZE), dtype=np.float32)


def advance_state(
    state: SamState,
    actions: np.ndarray,
    params: SamParams,
    shark_target: np.ndarray | None = None,
    out: np.ndarray | None = None,
    obs: np.ndarray | None = None,
) -> np.ndarray:
    """:func:`step_state` in place, by the compiled kernel
    (:func:`~sadrl.envs.sam_kernel.advance_in_place`): ``state`` becomes the new state,
    and the returned (N, 4) array (``out`` when given) holds each arena's reward,
    terminated, truncated and outcome (as floats)."""
    n = len(state.steps)
    if out is None:
        out = np.empty((n, 4), dtype=np.float64)
    flat_out = out.reshape(4 * n)  # a view (the kernel writes through it)
    flat = np.ascontiguousarray(actions, dtype=np.float64).reshape(2 * n)
    target = (
        _NO_TARGET
        if shark_target is None
        else np.ascontiguousarray(shark_target, dtype=np.float64).reshape(n, 2)
    )
    p = param_vector(params)
    if not advance_in_place(*state, flat, target, p, flat_out, _NO_OBS if obs is None else obs):
        raise InvalidActionError("actions must be finite (got NaN or inf)")
    return out
