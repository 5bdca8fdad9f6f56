"""Sharks and Minnows: the gym.Env shell (N = 1); the natively batched SB3 VecEnv is
:mod:`sadrl.envs.sharks_minnows_vec` (this module needs no Stable-Baselines3).

Both are thin shells over :mod:`sadrl.envs.sam_dynamics`; they check actions,
hold the state and the generators, and fill ``info``.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sadrl.envs.opponent import Opponent, check_opponent
from sadrl.envs.sam_dynamics import (
    LEARNING_SHARKS,
    OBS_SIZE,
    SamParams,
    SamState,
    observe,
    predicted_position,
    reset_state,
    rolled_position,
)
from sadrl.envs.sam_kernel import advance_in_place, param_vector
from sadrl.errors import InvalidActionError, InvalidParameterError, ResetNeededError

__all__ = ["SharksAndMinnowsEnv", "render_arena"]


def __getattr__(name: str) -> Any:
    """``SharksAndMinnowsVecEnv`` is still found here, loaded (with SB3) when asked for."""
    if name == "SharksAndMinnowsVecEnv":
        from sadrl.envs.sharks_minnows_vec import SharksAndMinnowsVecEnv

        return SharksAndMinnowsVecEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


RENDER_MODES = ("rgb_array",)
_FLOATS = (np.dtype(np.float32), np.dtype(np.float64))
_NO_TARGET = np.empty((0, 2), dtype=np.float64)


def _spaces() -> tuple[spaces.Box, spaces.Box]:
    obs = spaces.Box(-1.0, 1.0, shape=(OBS_SIZE,), dtype=np.float32)
    return obs, spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)


def _check_render_mode(render_mode: str | None) -> None:
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise InvalidParameterError(f"render_mode must be None or one of {RENDER_MODES}")


def _check_actions(actions: Any, n: int) -> np.ndarray:
    """Actions as an (n, 2) float64 array.

    Accepted: real numbers of shape ``(n, 2)`` (or ``(2,)`` for one arena). Other
    shapes (e.g. ``(2, 1)``), complex, boolean or non-numeric values and NaN/inf are an
    :class:`InvalidActionError`.
    """
    raw = np.asarray(actions)
    if raw.dtype.kind not in "iuf":
        raise InvalidActionError(f"actions must be real numbers, got dtype {raw.dtype}")
    if raw.shape != (n, 2) and not (n == 1 and raw.shape == (2,)):
        raise InvalidActionError(f"expected {n} action(s) of 2 numbers, got shape {raw.shape}")
    a = raw.astype(np.float64).reshape(n, 2)
    if not np.isfinite(a).all():
        raise InvalidActionError("actions must be finite (got NaN or inf)")
    return a


def learning_rule(params: SamParams) -> tuple[bool, str]:
    """Whether the shark learns (needs an opponent), and its rule for messages."""
    return params.shark_policy in LEARNING_SHARKS, f"shark_policy={params.shark_policy!r}"


class LearningShark:
    """The learning shark's mind (``"surrogate"`` or ``"rollout"``), shared by the arenas of
    one env: an :class:`~sadrl.envs.opponent.Opponent` (given to the env) that learns the
    minnow's (observation, action) pairs across episodes, and per-arena counts of the
    steps it steered by its model.

    Each step it remembers the pairs just played and, once its model is fitted, aims
    every shark at :func:`~sadrl.envs.sam_dynamics.predicted_position` of the minnow
    ``shark_lead_steps`` ahead under the predicted action (``"surrogate"``: one action
    held) or at :func:`~sadrl.envs.sam_dynamics.rolled_position` (``"rollout"``: the model
    applied step by step through the dynamics); before that it returns ``None`` (pure
    pursuit, the static shark).
    """

    def __init__(self, opponent: Opponent, n: int) -> None:
        self.opponent = opponent
        self.model_steps = np.zeros(n, dtype=np.int64)
        self.fallback_steps = np.zeros(n, dtype=np.int64)
        #: Arenas the shark learns from (None: all). An evaluation that plays one episode
        #: per arena unwatches finished arenas, whose auto-reset play is not scored.
        self.watched: np.ndarray | None = None

    def clear(self, index: np.ndarray) -> None:
        """Zero the step counts of arenas ``index`` (a new episode starts there)."""
        self.model_steps[index] = 0
        self.fallback_steps[index] = 0

    def target(
        self, state: SamState, obs: np.ndarray, actions: np.ndarray, params: SamParams
    ) -> np.ndarray | None:
        """Remember this step's pairs; the point each shark should steer toward (or None)."""
        seen = slice(None) if self.watched is None else self.watched
        self.opponent.observe(obs[seen], np.clip(actions, -1.0, 1.0)[seen])
        if not self.opponent.ready:
            self.fallback_steps += 1
            return None
        self.model_steps += 1
        if params.shark_policy == "rollout":
            return rolled_position(state, self.opponent.predict, params, params.shark_lead_steps)
        predicted = self.opponent.predict(obs)
        return predicted_position(state, predicted, params, params.shark_lead_steps)

    def finish(self, index: np.ndarray, rng: np.random.Generator) -> list[dict[str, Any]]:
        """Reports for the arenas whose episodes just ended, then a refit when due."""
        status = self.opponent.status()
        reports = [
            {
                **status,
                "model_steps": int(self.model_steps[i]),
                "fallback_steps": int(self.fallback_steps[i]),
                "fallback": bool(self.fallback_steps[i] > 0),
            }
            for i in index.tolist()
        ]
        self.clear(index)
        watched = len(index) if self.watched is None else int(self.watched[index].sum())
        self.opponent.end_episodes(watched, rng)
        return reports


class SharksAndMinnowsEnv(gym.Env):
    """A minnow must cross the arena to the goal wall past a pursuing shark (paper section 3.5).

    ## Description
    A continuous W x H arena (50 x 50). The minnow (the agent) starts at the left
    wall and must reach the right (goal) wall; a shark starts at the right wall and,
    by pure pursuit, turns each step within its own turn limit toward the minnow's
    current position. Both are Dubins cars (constant speed over a step, bounded turn
    rate), integrated exactly at 10 Hz. The shark is as fast as the minnow's top
    speed but less agile (turning radius 10 against 2), so evasion is possible.

    Measured difficulty with the defaults (1000 episodes each, equal-speed shark):
    a straight-line full-speed minnow wins 25 % (25-28 % over four seed sets) and is
    caught otherwise; random actions win 0 %; a reactive swerve rule (steer to the
    goal; when the live shark is ahead and within 12, turn at full rate away from
    its side; keep off the top and bottom walls) wins 41 %. None survive to the
    time limit; episodes last ~150-180 steps; 0-4 % of sharks are eliminated.
    Against the curriculum sharks (stationary, 0.25, 0.5 speed) the straight line
    wins 82, 71 and 56 %, the swerve rule 98, 97 and 95 %.

    ## Action Space
    ``Box(-1, 1, (2,), float32)``: speed = v_min + (a0 + 1) / 2 * (v_max - v_min)
    (0.5 to 2 per second); turn rate = a1 * speed / r_min (positive = left).
    Out-of-range actions are clipped; NaN or inf raise ``InvalidActionError``.

    ## Observation Space
    ``Box(-1, 1, (12,), float32)``: minnow x, y, cos, sin; shark x, y, cos, sin;
    shark - minnow dx, dy; distance; distance to the goal wall. Positions map the
    arena to [-1, 1], dx / W and dy / H, the distance maps [0, diagonal] to
    [-1, 1], the goal distance maps W - x in [0, W] to [-1, 1]. An eliminated shark
    keeps its last pose, with dx = dy = 0 and distance = +1 (as far as possible).

    ## Rewards
    Each step ``dense_reward_scale * x / W`` (1e-5 per step: at most 0.06 over a
    full 6000-step episode, ~0.001 in a typical one), plus R_task on the final
    step: +1 at the goal, -1 for hitting another wall or being caught, 0 at the
    time limit (``timeout_outcome``). ``info["task_outcome"]`` and
    ``info["is_success"]`` are set on the final step.

    ## Starting State
    Minnow at x = spawn_margin (1) heading right, shark at x = W - spawn_margin
    heading left, each at a uniform random height in [margin, H - margin].

    ## Episode End
    Terminated when the minnow reaches the goal wall (wins even if the shark is
    near), hits another wall, or comes closer than ``capture_radius`` (4) to a live
    shark. A shark that leaves the arena is eliminated; the minnow plays on.
    Truncated after ``max_steps`` (6000; the only step limit, none is registered).

    ## Arguments
    ``render_mode`` (None or "rgb_array"), ``params`` (a ``SamParams``) and any
    ``SamParams`` field as a keyword, e.g. ``shark_policy="stationary"`` or
    ``shark_speed_fraction=0.5`` for the curriculum stages.

    ## A shark that learns the minnow
    ``shark_policy="surrogate"`` gives a shark that learns the minnow's past
    (observation, action) pairs, across episodes, with the ``opponent`` the env is given
    (an :class:`~sadrl.envs.opponent.Opponent`, e.g.
    ``sadrl.adversaries.make_opponent("sadrl/SharksAndMinnows-v0")``; see
    :class:`LearningShark`), and steers toward where that model says the minnow will be
    ``shark_lead_steps`` steps ahead (``"rollout"``: the model rolled forward step by
    step). Until its first fit it is the pursuit shark; the
    final step's ``info["opponent"]`` counts the steps of each kind. Its memory
    survives ``reset()``.
    """

    #: ``sadrl_*`` keys: what the judge (:func:`sadrl.judge`) reads of this env — the
    #: opponent sees the full observation; the learning shark is its exploiting
    #: opponent, with its speed as the strength knob.
    metadata: dict[str, Any] = {  # noqa: RUF012
        "render_modes": list(RENDER_MODES),
        "render_fps": 10,
        "sadrl_views": {"full": None},
        "sadrl_default_view": "full",
        "sadrl_exploiter": {
            "kwargs": {"shark_policy": "surrogate"},
            "strength": {"shark_speed_fraction": float},
        },
    }
    timeout_outcome = 0.0
    #: the final step\'s info always holds ``task_outcome`` (see sadrl.SurrogateDeception)
    reports_task_outcome = True

    def __init__(
        self,
        render_mode: str | None = None,
        params: SamParams | None = None,
        opponent: Opponent | None = None,
        **overrides: Any,
    ) -> None:
        _check_render_mode(render_mode)
        self.params = SamParams.from_kwargs(params, **overrides)
        self.render_mode = render_mode
        self.observation_space, self.action_space = _spaces()
        self._state: SamState | None = None
        self._obs: np.ndarray | None = None
        opponent = check_opponent(opponent, *learning_rule(self.params))
        self.shark = None if opponent is None else LearningShark(opponent, 1)
        self._out = np.zeros(4, dtype=np.float64)  # the kernel's results (no view of it kept)
        self._p_of: tuple[SamParams, np.ndarray] | None = None  # params, param_vector

    @property
    def max_episode_steps(self) -> int:
        """The env's own step limit (``max_steps``): the horizon H of its episodes."""
        return self.params.max_steps

    @property
    def state(self) -> SamState | None:
        """The current arena (a batch of one), or None before the first reset."""
        return self._state

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self._state = reset_state(self.np_random, 1, self.params)
        self._obs = observe(self._state, self.params)
        if self.shark is not None:  # an episode cut short (e.g. by an outer TimeLimit)
            self.shark.clear(np.array([0]))
        return self._obs[0], {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        state = self._state
        if state is None or state.done[0]:
            raise ResetNeededError("call reset() before step() and after an episode ends")
        target = None
        if (
            type(action) is np.ndarray
            and action.shape == (2,)
            and action.dtype in _FLOATS
            and self.shark is None
        ):
            flat = action  # the kernel checks that it is finite
        else:
            actions = _check_actions(action, 1)
            if self.shark is not None:
                aim = self.shark.target(state, self._obs, actions, self.params)
                if aim is not None:
                    target = np.ascontiguousarray(aim, dtype=np.float64).reshape(1, 2)
            flat = actions.reshape(2)
        out, params = self._out, self.params
        if self._p_of is None or self._p_of[0] is not params:
            self._p_of = (params, param_vector(params))
        p = self._p_of[1]
        # the arena is stepped in place (one kernel call: the rules of sam_dynamics.step_state)
        obs = np.empty((1, OBS_SIZE), dtype=np.float32)
        target = _NO_TARGET if target is None else target
        if not advance_in_place(*state, flat, target, p, out, obs):
            raise InvalidActionError("actions must be finite (got NaN or inf)")
        self._obs = obs
        reward, terminated, truncated, outcome = out.tolist()
        if terminated or truncated:
            info = {"task_outcome": outcome, "is_success": outcome > 0}
            if self.shark is not None:
                info["opponent"] = self.shark.finish(np.array([0]), self.np_random)[0]
            return obs[0], reward, terminated != 0.0, truncated != 0.0, info
        return obs[0], reward, False, False, {}

    def render(self) -> np.ndarray | None:
        if self.render_mode is None or self._state is None:
            return None
        return render_arena(self._state, 0, self.params)


def render_arena(state: SamState, index: int, params: SamParams, size: int = 256) -> np.ndarray:
    """An RGB picture (uint8, numpy only) of arena ``index``: goal wall green, minnow blue,
    shark red with its capture ring (grey once eliminated)."""
    scale = size / max(params.arena_width, params.arena_height)
    h, w = round(params.arena_height * scale), round(params.arena_width * scale)
    img = np.full((h, w, 3), 255, dtype=np.uint8)
    rows, cols = np.mgrid[0:h, 0:w]
    px, py = (cols + 0.5) / scale, params.arena_height - (rows + 0.5) / scale
    img[:, -3:] = (40, 170, 60)

    def disc(xy: np.ndarray, radius: float, colour: tuple[int, int, int], ring: bool = False):
        d2 = (px - xy[0]) ** 2 + (py - xy[1]) ** 2
        mask = d2 <= radius**2
        if ring:
            mask &= d2 >= (radius - 1.5 / scale) ** 2
        img[mask] = colour

    shark, minnow = state.shark_xy[index], state.minnow_xy[index]
    alive = bool(state.shark_alive[index])
    disc(shark, params.capture_radius, (240, 150, 150) if alive else (200, 200, 200), ring=True)
    disc(shark, 1.0, (210, 30, 30) if alive else (120, 120, 120))
    disc(minnow, 0.8, (30, 80, 220))
    for xy, heading, colour in (
        (minnow, state.minnow_heading[index], (10, 30, 120)),
        (shark, state.shark_heading[index], (110, 0, 0)),
    ):
        nose = xy + 1.6 * np.array([np.cos(heading), np.sin(heading)])
        disc(nose, 0.4, colour)
    return img
