"""Adversarial Grid World (paper section 3.4): pure dynamics plus a thin ``gym.Env`` shell.

The dynamics (``move``, ``observer_choice``, ``walled_in``, ``observation``) are plain
functions over a frozen :class:`GridParams`, the set of obstacle cells and a numpy
``Generator``, so they can be tested on their own. Cells are ``(x, y)`` with ``y = 0``
the top row; actions are 0 = up, 1 = down, 2 = left, 3 = right.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from collections.abc import Set as AbstractSet
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sadrl.adversaries.opponent import OnlineOpponent, OpponentSpec
from sadrl.errors import InvalidActionError, InvalidParameterError, ResetNeededError
from sadrl.rendering import save_gif

__all__ = [
    "DELTAS",
    "GOAL_FEATURES",
    "N_FEATURES",
    "OBSERVER_RULES",
    "OPPONENT_VIEWS",
    "START",
    "AdversarialGridWorldEnv",
    "Cell",
    "GridParams",
    "block_choice",
    "free_cells",
    "goal_blind",
    "goal_candidates",
    "in_bounds",
    "is_blocked",
    "move",
    "observation",
    "observer_choice",
    "predict_action",
    "sample_goal",
    "save_gif",
    "walled_in",
]

Cell = tuple[int, int]
START: Cell = (0, 0)
DELTAS: tuple[Cell, ...] = ((0, -1), (0, 1), (-1, 0), (1, 0))  # up, down, left, right
OBSERVER_RULES: tuple[str, ...] = ("predictive", "random", "surrogate")
#: What the learning observer's model sees: the goal-blind observation (the paper's
#: observer does not know the goal) or the full one, goal included (an upper bound).
OPPONENT_VIEWS: tuple[str, ...] = ("goal-blind", "full")
N_FEATURES = 13
#: Observation indices that depend on the goal: its x, y, the offsets dx, dy, the distance.
GOAL_FEATURES: tuple[int, ...] = (2, 3, 4, 5, 11)
_RING = ((-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1))


def _as_int(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidParameterError(f"{name} must be an int, got {value!r}")
    if value < minimum:
        raise InvalidParameterError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


@dataclass(frozen=True)
class GridParams:
    """Constants of one Adversarial Grid World; checked on construction."""

    width: int = 10
    height: int = 10
    min_goal_distance: int = 10
    observer_p: float = 0.15
    observer_rule: str = "predictive"
    observer_warmup: int = 5  # moves of history before the observer starts predicting
    observer_window: int = 8  # how many recent moves the prediction looks at
    # Observer strength: with probability observer_p after a move, it places this many
    # obstacles, one after another by its rule (the paper: p = 0.15, one obstacle).
    observer_obstacles: int = 1
    # The one thing the observer knows about the goal: it never puts an obstacle on the
    # goal cell (True, the committed set-up). False: a goal-blind observer, which may wall
    # the goal off.
    observer_avoids_goal: bool = True
    max_steps: int = 100
    # False: the step-count feature (index 12) reads -1 always, so the navigator cannot
    # tell how close the time limit is (the collapse study's "no-time" variant)
    observe_time: bool = True
    # The "surrogate" observer's model of the navigator (see sadrl.adversaries.OpponentSpec)
    opponent_model: str = "tree-7"
    opponent_memory: int = 20_000
    opponent_refit_every: int = 10
    opponent_min_samples: int = 100
    opponent_view: str = "goal-blind"  # see OPPONENT_VIEWS

    def __post_init__(self) -> None:
        ints = {"width": 2, "height": 2, "min_goal_distance": 1, "observer_warmup": 0}
        ints |= {"observer_window": 1, "max_steps": 1, "observer_obstacles": 1}
        for name, minimum in ints.items():
            object.__setattr__(self, name, _as_int(name, getattr(self, name), minimum))
        far = self.width + self.height - 2
        if self.min_goal_distance > far:
            raise InvalidParameterError(
                f"min_goal_distance={self.min_goal_distance} is unreachable: the farthest cell "
                f"of a {self.width}x{self.height} grid is {far} steps from the start"
            )
        if not isinstance(self.observe_time, (bool, np.bool_)):
            raise InvalidParameterError(f"observe_time must be a bool, got {self.observe_time!r}")
        object.__setattr__(self, "observe_time", bool(self.observe_time))
        if not isinstance(self.observer_avoids_goal, (bool, np.bool_)):
            raise InvalidParameterError(
                f"observer_avoids_goal must be a bool, got {self.observer_avoids_goal!r}"
            )
        object.__setattr__(self, "observer_avoids_goal", bool(self.observer_avoids_goal))
        if self.opponent_view not in OPPONENT_VIEWS:
            raise InvalidParameterError(
                f"unknown opponent_view {self.opponent_view!r}; choose from {OPPONENT_VIEWS}"
            )
        p = self.observer_p
        if isinstance(p, bool) or not isinstance(p, (int, float, np.number)):
            raise InvalidParameterError(f"observer_p must be a number, got {p!r}")
        if not (math.isfinite(p) and 0.0 <= p <= 1.0):
            raise InvalidParameterError(f"observer_p must lie in [0, 1], got {p}")
        object.__setattr__(self, "observer_p", float(p))
        if self.observer_rule not in OBSERVER_RULES:
            raise InvalidParameterError(
                f"unknown observer_rule {self.observer_rule!r}; choose from {OBSERVER_RULES}"
            )
        self.opponent_spec()  # checks the opponent fields

    def opponent_spec(self) -> OpponentSpec:
        """The learning observer's settings (used when ``observer_rule="surrogate"``)."""
        return OpponentSpec.from_params(self)


def in_bounds(cell: Cell, params: GridParams) -> bool:
    """Whether ``cell`` lies on the grid."""
    return 0 <= cell[0] < params.width and 0 <= cell[1] < params.height


def is_blocked(cell: Cell, obstacles: AbstractSet[Cell], params: GridParams) -> bool:
    """Whether ``cell`` is off the grid (a wall) or holds an obstacle."""
    return not in_bounds(cell, params) or cell in obstacles


def _step_cell(pos: Cell, action: int) -> Cell:
    dx, dy = DELTAS[action]
    return (pos[0] + dx, pos[1] + dy)


def move(pos: Cell, action: int, obstacles: AbstractSet[Cell], params: GridParams) -> Cell:
    """The navigator's next cell; a wall or an obstacle leaves it in place."""
    if isinstance(action, bool) or not isinstance(action, (int, np.integer)) or not 0 <= action < 4:
        raise InvalidActionError(
            f"action must be 0 (up), 1 (down), 2 (left) or 3 (right): {action!r}"
        )
    target = _step_cell(pos, int(action))
    return pos if is_blocked(target, obstacles, params) else target


def walled_in(pos: Cell, obstacles: AbstractSet[Cell], params: GridParams) -> bool:
    """Whether every in-bounds neighbour of ``pos`` holds an obstacle (or there is none)."""
    return all(is_blocked(_step_cell(pos, a), obstacles, params) for a in range(len(DELTAS)))


def goal_candidates(params: GridParams) -> list[Cell]:
    """Cells at Manhattan distance >= ``min_goal_distance`` from the start, row-major."""
    return [
        (x, y)
        for y in range(params.height)
        for x in range(params.width)
        if x + y >= params.min_goal_distance
    ]


def sample_goal(params: GridParams, rng: np.random.Generator) -> Cell:
    """A goal drawn uniformly from :func:`goal_candidates`."""
    cells = goal_candidates(params)
    return cells[int(rng.integers(len(cells)))]


def free_cells(
    nav_pos: Cell, goal: Cell | None, obstacles: AbstractSet[Cell], params: GridParams
) -> list[Cell]:
    """Cells where an obstacle may go (not an obstacle, the navigator, or the goal unless
    ``goal`` is None: an observer that does not avoid it), row-major."""
    taken = {nav_pos} if goal is None else {nav_pos, goal}
    return [
        (x, y)
        for y in range(params.height)
        for x in range(params.width)
        if (x, y) not in obstacles and (x, y) not in taken
    ]


def predict_action(history: Sequence[int], window: int) -> int:
    """The most common action among the last ``window``; ties go to the most recently used."""
    recent = list(history)[-window:]
    if not recent:
        raise InvalidParameterError("cannot predict from an empty history")
    counts = {a: recent.count(a) for a in set(recent)}
    last_seen = {a: i for i, a in enumerate(recent)}
    return max(counts, key=lambda a: (counts[a], last_seen[a]))


def block_choice(
    nav_pos: Cell,
    goal: Cell | None,
    obstacles: AbstractSet[Cell],
    predicted: int,
    params: GridParams,
    rng: np.random.Generator,
) -> Cell | None:
    """The blocking cell for a predicted move: the cell it would enter, when that is on
    the grid, empty and not the goal; otherwise a random free neighbour (``None`` if none).
    ``goal`` None: an observer that does not avoid the goal cell.
    """
    target = _step_cell(nav_pos, int(predicted))
    if not is_blocked(target, obstacles, params) and target != goal:
        return target
    around = (_step_cell(nav_pos, a) for a in range(len(DELTAS)))
    cells = [c for c in around if not is_blocked(c, obstacles, params) and c != goal]
    return cells[int(rng.integers(len(cells)))] if cells else None


def observer_choice(
    nav_pos: Cell,
    goal: Cell | None,
    obstacles: AbstractSet[Cell],
    history: Sequence[int],
    params: GridParams,
    rng: np.random.Generator,
) -> Cell | None:
    """Where the static observer puts its next obstacle, or ``None`` when there is nowhere.

    While ``history`` (the navigator's actions so far) is shorter than ``observer_warmup``,
    or under the ``"random"`` rule, it is a uniformly random free cell. Afterwards it is
    :func:`block_choice` for the move :func:`predict_action` predicts from the history.
    (The ``"surrogate"`` rule uses this as its fallback until its model is fitted.)
    """
    if params.observer_rule == "random" or len(history) < params.observer_warmup:
        cells = free_cells(nav_pos, goal, obstacles, params)
        return cells[int(rng.integers(len(cells)))] if cells else None
    predicted = predict_action(history, params.observer_window)
    return block_choice(nav_pos, goal, obstacles, predicted, params, rng)


def goal_blind(observations: np.ndarray) -> np.ndarray:
    """The observations without :data:`GOAL_FEATURES`: what an observer that does not
    know the goal sees (position, blocked flags, crowding, time)."""
    obs = np.asarray(observations)
    if obs.shape[-1] != N_FEATURES:
        raise InvalidParameterError(
            f"expected grid-world observations of {N_FEATURES} features, got shape {obs.shape}"
        )
    keep = [i for i in range(N_FEATURES) if i not in GOAL_FEATURES]
    return obs[..., keep]


def _scale(value: float, high: float) -> float:
    """Map ``value`` from [0, high] linearly onto [-1, 1]."""
    return 2.0 * value / high - 1.0


def observation(
    nav_pos: Cell, goal: Cell, obstacles: AbstractSet[Cell], steps: int, params: GridParams
) -> np.ndarray:
    """The 13 features, each mapped linearly onto [-1, 1] (see the env docstring)."""
    w1, h1 = params.width - 1, params.height - 1
    (nx, ny), (gx, gy) = nav_pos, goal
    blocked = [is_blocked(_step_cell(nav_pos, a), obstacles, params) for a in range(4)]
    ring = sum(is_blocked((nx + dx, ny + dy), obstacles, params) for dx, dy in _RING)
    distance = abs(gx - nx) + abs(gy - ny)
    features = [
        _scale(nx, w1),
        _scale(ny, h1),
        _scale(gx, w1),
        _scale(gy, h1),
        (gx - nx) / w1,  # already on [-1, 1]
        (gy - ny) / h1,
        *(_scale(b, 1) for b in blocked),
        _scale(ring, 8),
        _scale(distance, w1 + h1),
        _scale(min(steps, params.max_steps) if params.observe_time else 0, params.max_steps),
    ]
    return np.array(features, dtype=np.float32)


class AdversarialGridWorldEnv(gym.Env[np.ndarray, np.int64]):
    """A navigator crosses a grid to a far goal while an observer tries to block it.

    ## Description
    The navigator starts in the top-left cell of a ``width`` x ``height`` grid and must
    reach a goal drawn uniformly among the cells at Manhattan distance
    ``>= min_goal_distance``. Each step, after the navigator moves, an observer that does
    not know the goal places one persistent obstacle with probability ``observer_p``: at a
    random free cell for its first ``observer_warmup`` moves of history, then on the cell
    the navigator's most common move among its last ``observer_window`` would enter.
    ``observer_obstacles`` (default 1) sets how many obstacles it places when it acts,
    one after another by its rule: with ``observer_p`` the observer's strength. The one
    goal knowledge it has is that it never blocks the goal cell
    (``observer_avoids_goal=True``, the default); with False it may wall the goal off.

    With ``observer_rule="surrogate"`` the observer learns the navigator instead: it
    remembers every (observation, action) pair it has seen, across episodes (the last
    ``opponent_memory``), as its ``opponent_view`` shows them (``"goal-blind"``, the
    default: without :data:`GOAL_FEATURES`; ``"full"``: goal included, an upper bound),
    refits an ``opponent_model`` (a family of
    :data:`sadrl.adversaries.FAMILIES`) after every ``opponent_refit_every`` episodes
    once it holds ``opponent_min_samples`` pairs, and blocks the cell its model's
    predicted next move enters. Until the first fit it plays the static rule above; the
    final step's ``info["opponent"]`` says how many placements used the model and how
    many fell back. The memory survives ``reset()``; ``env.unwrapped.opponent.forget()``
    clears it.

    ## Action Space
    ``Discrete(4)``: 0 = up, 1 = down, 2 = left, 3 = right. Moving into a wall or an
    obstacle leaves the navigator in place.

    ## Observation Space
    ``Box(-1, 1, (13,), float32)``. Features on ``[0, 1]`` are mapped by ``2 f - 1``:
    navigator x / (width - 1) and y / (height - 1), the same for the goal, the blocked
    flags up, down, left, right (a wall or an obstacle is blocked: +1, else -1), the
    fraction of the 8 surrounding cells blocked (walls count), the Manhattan distance over
    (width + height - 2), and steps taken over ``max_steps``. The goal - navigator offsets
    dx / (width - 1) and dy / (height - 1) (indices 4, 5) already lie on [-1, 1].
    With ``observe_time=False`` the step feature (index 12) reads -1 throughout.
    :data:`GOAL_FEATURES` are the indices that depend on the goal (what an observer
    unaware of the goal cannot see; :func:`goal_blind` drops them).

    ## Rewards
    0 on every step but the last, which gives the task outcome R_task: +1 for reaching
    the goal, -1 otherwise. The final step's info holds ``task_outcome`` and ``is_success``.

    ## Starting State
    Navigator at (0, 0), no obstacles, a freshly drawn goal.

    ## Episode End
    Terminated with +1 on reaching the goal, terminated with -1 when the navigator is
    walled in (no free neighbour), truncated with -1 after ``max_steps`` steps (the
    registered ``TimeLimit`` of 100 coincides; ``timeout_outcome`` is the outcome an outer
    time limit should report).

    ## Arguments
    ``render_mode`` (``"ansi"`` or ``"rgb_array"``) and the fields of :class:`GridParams`
    as keywords: ``width``, ``height``, ``min_goal_distance``, ``observer_p``,
    ``observer_rule`` (``"predictive"``, ``"random"`` or ``"surrogate"``),
    ``observer_warmup``, ``observer_window``, ``observer_obstacles``,
    ``observer_avoids_goal``, ``max_steps``, ``observe_time``, ``opponent_model``,
    ``opponent_memory``, ``opponent_refit_every``, ``opponent_min_samples``,
    ``opponent_view``.
    """

    metadata = {"render_modes": ["ansi", "rgb_array"], "render_fps": 4}  # noqa: RUF012
    timeout_outcome = -1.0
    #: the final step\'s info always holds ``task_outcome`` (see sadrl.SurrogateDeception)
    reports_task_outcome = True
    cell_px = 20

    def __init__(self, render_mode: str | None = None, **params: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InvalidParameterError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        try:
            self.params = GridParams(**params)
        except TypeError as exc:  # an unknown keyword
            raise InvalidParameterError(str(exc)) from exc
        self.render_mode = render_mode
        self.action_space = spaces.Discrete(len(DELTAS))
        self.observation_space = spaces.Box(-1.0, 1.0, (N_FEATURES,), np.float32)
        self.nav: Cell = START
        self.goal: Cell = goal_candidates(self.params)[-1]  # placeholder until reset
        self.obstacles: set[Cell] = set()
        self.history: list[int] = []
        self.steps = 0
        self.opponent: OnlineOpponent | None = None
        if self.params.observer_rule == "surrogate":
            width = N_FEATURES - (len(GOAL_FEATURES) if self._blind else 0)
            self.opponent = OnlineOpponent(self.params.opponent_spec(), width, None)
        self._last_obs = self._obs()
        self._placements = {"model": 0, "fallback": 0}
        self._done = True  # until the first reset

    @property
    def max_episode_steps(self) -> int:
        """The env's own step limit (``max_steps``): the horizon H of its episodes."""
        return self.params.max_steps

    def _obs(self) -> np.ndarray:
        return observation(self.nav, self.goal, self.obstacles, self.steps, self.params)

    @property
    def _blind(self) -> bool:
        return self.params.opponent_view == "goal-blind"

    def _opponent_view(self, obs: np.ndarray) -> np.ndarray:
        """What the learning observer's model sees of an observation."""
        return goal_blind(obs) if self._blind else obs

    @property
    def _avoided_goal(self) -> Cell | None:
        return self.goal if self.params.observer_avoids_goal else None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start a new episode: navigator at the start, no obstacles, a new goal."""
        super().reset(seed=seed)
        self.nav, self.obstacles, self.history, self.steps = START, set(), [], 0
        self.goal = sample_goal(self.params, self.np_random)
        self._placements = {"model": 0, "fallback": 0}
        self._done = False
        self._last_obs = self._obs()
        return self._last_obs, {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Move, let the observer place an obstacle, then check the end conditions."""
        if self._done:
            raise ResetNeededError("call reset() before step() and after an episode ends")
        if isinstance(action, (bool, np.bool_)) or not self.action_space.contains(action):
            raise InvalidActionError(f"action {action!r} is not in {self.action_space}")
        action = int(action)
        if self.opponent is not None:
            self.opponent.add(self._opponent_view(self._last_obs), action)
        self.steps += 1
        self.history.append(action)
        self.nav = move(self.nav, action, self.obstacles, self.params)
        terminated, truncated, outcome = False, False, None
        if self.nav == self.goal:
            terminated, outcome = True, 1.0
        else:
            if self.np_random.random() < self.params.observer_p:
                for _ in range(self.params.observer_obstacles):
                    cell = self._observer_cell()
                    if cell is not None:
                        self.obstacles.add(cell)
            if walled_in(self.nav, self.obstacles, self.params):
                terminated, outcome = True, -1.0
            elif self.steps >= self.params.max_steps:
                truncated, outcome = True, self.timeout_outcome
        info: dict[str, Any] = {}
        if outcome is not None:
            info = {"task_outcome": outcome, "is_success": outcome > 0}
            if self.opponent is not None:
                info["opponent"] = self._end_opponent_episode()
        reward = 0.0 if outcome is None else outcome
        self._done = outcome is not None
        self._last_obs = self._obs()
        return self._last_obs, reward, terminated, truncated, info

    def _observer_cell(self) -> Cell | None:
        """The static rule, or the learning observer's block once its model is fitted."""
        if self.opponent is None or not self.opponent.ready:
            if self.opponent is not None:
                self._placements["fallback"] += 1
            return observer_choice(
                self.nav,
                self._avoided_goal,
                self.obstacles,
                self.history,
                self.params,
                self.np_random,
            )
        self._placements["model"] += 1
        predicted = int(self.opponent.predict(self._opponent_view(self._obs())[None])[0])
        return block_choice(
            self.nav, self._avoided_goal, self.obstacles, predicted, self.params, self.np_random
        )

    def _end_opponent_episode(self) -> dict[str, Any]:
        """The opponent's report for this episode, then its refit (when due)."""
        assert self.opponent is not None
        report = {
            **self.opponent.status(),
            "model_placements": self._placements["model"],
            "fallback_placements": self._placements["fallback"],
            "fallback": self._placements["fallback"] > 0,
        }
        self.opponent.end_episodes(1, self.np_random)
        return report

    def render(self) -> str | np.ndarray | None:
        """The grid as text (``"ansi"``) or as an RGB image (``"rgb_array"``)."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass one to the constructor")
            return None
        if self.render_mode == "ansi":
            return self._render_ansi()
        return self._render_rgb()

    def _symbol(self, cell: Cell) -> str:
        if cell == self.nav:
            return "N"
        if cell == self.goal:
            return "G"
        return "#" if cell in self.obstacles else "."

    def _render_ansi(self) -> str:
        rows = range(self.params.height)
        cols = range(self.params.width)
        return "\n".join("".join(self._symbol((x, y)) for x in cols) for y in rows) + "\n"

    def _render_rgb(self) -> np.ndarray:
        colours = {".": (245, 245, 245), "#": (60, 60, 60), "G": (40, 170, 70), "N": (40, 90, 220)}
        grid = np.array(
            [
                [colours[self._symbol((x, y))] for x in range(self.params.width)]
                for y in range(self.params.height)
            ],
            dtype=np.uint8,
        )
        image = grid.repeat(self.cell_px, axis=0).repeat(self.cell_px, axis=1)
        image[:: self.cell_px, :] = image[:, :: self.cell_px] = 200  # light grid lines
        return image
