"""Adversarial Grid World (paper section 3.4): a thin ``gym.Env`` shell over the kernels.

The dynamics live in :mod:`sadrl.envs.grid_dynamics` and its compiled kernels
(:mod:`sadrl.envs.grid_kernel`); this env runs them on a batch of one arena, as the
VecEnv (:mod:`sadrl.envs.grid_world_vec`) runs them on many, so both play the same
episodes for the same seed. A step with the static observer and no decoys is one
kernel call. Cells are ``(x, y)`` with ``y = 0`` the top row; actions are
0 = up, 1 = down, 2 = left, 3 = right.
"""

from __future__ import annotations

from collections.abc import Set as AbstractSet
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sadrl.envs.grid_dynamics import (
    DELTAS,
    GOAL_FEATURES,
    N_FEATURES,
    OBSERVER_RULES,
    START,
    Cell,
    GridBatch,
    GridParams,
    batch_observation,
    candidate_sets,
    goal_blind,
    goal_blind_columns,
    goal_candidates,
    in_bounds,
    kernel_rng,
    reset_arenas,
    step_arenas,
)
from sadrl.envs.grid_kernel import grid_step
from sadrl.envs.grid_observation import kernel_params
from sadrl.envs.opponent import Opponent, check_opponent
from sadrl.envs.streams import Draws
from sadrl.errors import InvalidActionError, InvalidParameterError, ResetNeededError
from sadrl.rendering import save_gif

__all__ = [
    "DELTAS",
    "GOAL_FEATURES",
    "N_FEATURES",
    "OBSERVER_RULES",
    "START",
    "AdversarialGridWorldEnv",
    "Cell",
    "GridParams",
    "declared",
    "goal_blind",
    "goal_blind_columns",
    "goal_candidates",
    "in_bounds",
    "learning_rule",
    "save_gif",
]


def declared(params: GridParams) -> dict[str, Any]:
    """The env's metadata for ``params``: its views depend on the decoys (the judge reads
    them here; see the class's ``metadata``). ``candidates`` is the recognisers' view:
    goal-blind columns, with the sorted candidate set from ``info["candidates"]``."""
    blind = list(goal_blind_columns(params))
    views: dict[str, list[int] | None] = {"goal-blind": blind, "full": None}
    goals: dict[str, str] = {}
    if params.decoys:
        views["candidates"] = blind
        goals = {  # the goal-based deception objectives' readers (sadrl.objectives)
            "sadrl_goal_state": "sadrl.envs.grid_goals:grid_goal_state",
            "sadrl_goal_swap": "sadrl.envs.grid_goals:grid_goal_swap",
        }
    return {**AdversarialGridWorldEnv.metadata, "sadrl_views": views, **goals}


def learning_rule(params: GridParams) -> tuple[bool, str]:
    """Whether the observer learns (needs an opponent), and its rule for messages."""
    return params.observer_rule == "surrogate", f"observer_rule={params.observer_rule!r}"


_ROW0 = np.zeros(1, dtype=np.int64)


def _as_action(action: Any, space: spaces.Discrete) -> int:
    """``action`` as an int of ``space`` (an int, a numpy integer or a 0-d integer
    array); anything else, booleans included, is an :class:`InvalidActionError`."""
    if isinstance(action, np.ndarray) and action.shape == () and action.dtype.kind in "iu":
        action = action.item()
    if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)):
        raise InvalidActionError(f"action {action!r} is not in {space}")
    if not 0 <= action < space.n:
        raise InvalidActionError(f"action {action!r} is not in {space}")
    return int(action)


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

    With ``observer_rule="surrogate"`` the observer learns the navigator instead, through
    the ``opponent`` the env is given (an :class:`~sadrl.envs.opponent.Opponent`, e.g.
    ``sadrl.adversaries.make_opponent("sadrl/AdversarialGridWorld-v0")``: it remembers
    every (observation, action) pair it sees, across episodes, refits between episodes,
    and the observer blocks the cell its predicted next move enters). Until it is
    fitted the observer plays the static rule above; the final step's
    ``info["opponent"]`` says how many placements used the model and how many fell back.
    The opponent's memory survives ``reset()``.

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
    With ``observe_time=False`` the step feature (index 12) reads -1 throughout. With
    ``decoys=K`` each decoy's x, y follow (indices 13 + 2j, 14 + 2j), mapped as the
    goal's: ``Box(-1, 1, (13 + 2K,))``.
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
    ``observer_avoids_goal``, ``max_steps``, ``observe_time``, ``decoys``,
    ``decoy_separation``; and ``opponent`` (for ``observer_rule="surrogate"`` only).

    ## Decoy goals
    With ``decoys=K`` (``sadrl/DecoyGridWorld-v0``: K = 2) each episode draws K + 1
    candidates from the goal cells, pairwise at Manhattan distance >=
    ``decoy_separation`` (default 6), and makes one of them, uniformly, the real goal:
    its index among the sorted candidates carries no information. The candidates,
    sorted by (x, y), are ``info["candidates"]`` at reset and :attr:`candidates`; every
    step's info holds ``new_obstacles`` (the cells the observer blocked that step), what
    a recogniser that watches the observer knows. The observer never blocks the real
    goal (it may block a decoy); the decoys are scenery, reaching one ends nothing.
    """

    #: ``sadrl_*`` keys: what the judge (:func:`sadrl.judge`) reads of this env — the
    #: observer's views (columns; None = the full observation) and the default one, the
    #: exploiting opponent (the env keywords that switch it on, and its strength knobs)
    #: and the goal recogniser ("module:function", imported by the judge, not here).
    metadata = {  # noqa: RUF012
        "render_modes": ["ansi", "rgb_array"],
        "render_fps": 4,
        "sadrl_views": {"goal-blind": list(goal_blind_columns(GridParams())), "full": None},
        "sadrl_default_view": "goal-blind",
        "sadrl_exploiter": {
            "kwargs": {"observer_rule": "surrogate"},
            "strength": {"observer_p": float, "observer_obstacles": int},
        },
        "sadrl_recogniser": "sadrl.adversaries.goal_recognition:env_recognition_curve",
        "sadrl_goal_paths": "sadrl.adversaries.cost_difference:grid_episodes",
    }
    timeout_outcome = -1.0
    #: the final step\'s info always holds ``task_outcome`` (see sadrl.SurrogateDeception)
    reports_task_outcome = True
    cell_px = 20

    def __init__(
        self, render_mode: str | None = None, opponent: Opponent | None = None, **params: Any
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InvalidParameterError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        self.params = GridParams.from_kwargs(params)
        self.opponent = check_opponent(opponent, *learning_rule(self.params))
        self.render_mode = render_mode
        self.action_space = spaces.Discrete(len(DELTAS))
        self.observation_space = spaces.Box(-1.0, 1.0, (self.params.n_features,), np.float32)
        self.metadata = declared(self.params)
        self._candidates = np.array(goal_candidates(self.params), dtype=np.int64)
        self._batch = GridBatch(1, self.params)
        self._batch_of: GridParams | None = None  # the params self._batch was made for
        self._batch.goal[0] = self._candidates[-1]  # a placeholder until reset
        self._last_obs = self._obs()
        self._placements = np.zeros(2, dtype=np.int64)  # model, fallback
        self._done = True  # until the first reset
        # step's one-call path: (params, q, features, n_features, observer_p), and
        # (generator, its GeneratorForm: rebuilt, not copied, by pickling); None until
        # set up (see _step)
        self._kernel: tuple[GridParams, np.ndarray, np.ndarray, int, float] | None = None
        self._rng_of: tuple[np.random.Generator | None, Any] = (None, None)
        self._act = np.zeros(1, dtype=np.int64)
        self._out = np.zeros(5, dtype=np.float64)  # the kernel's results (no view of it kept)

    @property
    def max_episode_steps(self) -> int:
        """The env's own step limit (``max_steps``): the horizon H of its episodes."""
        return self.params.max_steps

    @property
    def nav(self) -> Cell:
        """The navigator's cell."""
        return (int(self._batch.nav[0, 0]), int(self._batch.nav[0, 1]))

    @property
    def goal(self) -> Cell:
        """The goal cell (settable, e.g. to set up a scenario)."""
        return (int(self._batch.goal[0, 0]), int(self._batch.goal[0, 1]))

    @goal.setter
    def goal(self, cell: Cell) -> None:
        self._batch.goal[0] = self._on_grid(cell)

    @property
    def decoys(self) -> tuple[Cell, ...]:
        """The decoy cells of this episode (empty without decoys; settable, e.g. to set
        up a scenario)."""
        return tuple((int(x), int(y)) for x, y in self._batch.decoys[0])

    @decoys.setter
    def decoys(self, cells: tuple[Cell, ...]) -> None:
        if len(cells) != self.params.decoys:
            raise InvalidParameterError(f"this env has {self.params.decoys} decoys")
        for cell in cells:
            self._on_grid(cell)
        self._batch.decoys[0] = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        self._last_obs = self._obs()

    def _on_grid(self, cell: Cell) -> Cell:
        """``cell``, checked to lie on the grid (the kernels index their tables by it)."""
        if not (len(cell) == 2 and in_bounds((int(cell[0]), int(cell[1])), self.params)):
            raise InvalidParameterError(f"cell {cell!r} is not on the grid")
        return cell

    @property
    def candidates(self) -> tuple[Cell, ...] | None:
        """The episode's candidate goals, the real one among its decoys, sorted by (x, y)
        so that the order never tells which is real; None without decoys. The judge
        reads it here (and ``info["candidates"]`` at reset holds the same)."""
        if not self.params.decoys:
            return None
        return tuple((int(x), int(y)) for x, y in candidate_sets(self._batch)[0])

    @property
    def obstacles(self) -> frozenset[Cell]:
        """The obstacle cells (read-only; assign a set to change them)."""
        ys, xs = np.nonzero(self._batch.obstacles[0])
        return frozenset((int(x), int(y)) for x, y in zip(xs, ys, strict=True))

    @obstacles.setter
    def obstacles(self, cells: AbstractSet[Cell]) -> None:
        grid = np.zeros((self.params.height, self.params.width), dtype=bool)
        for x, y in cells:
            grid[y, x] = True
        self._batch.obstacles[0] = grid

    @property
    def steps(self) -> int:
        """Steps taken in this episode."""
        return int(self._batch.steps[0])

    @property
    def history(self) -> list[int]:
        """The navigator's actions so far in this episode."""
        return self._batch.history[0, : self.steps].astype(int).tolist()

    def _obs(self) -> np.ndarray:
        return batch_observation(self._batch, self.params)[0]

    def _draws(self) -> Draws:
        """Draws on the env's generator (rebuilt when ``np_random`` is replaced)."""
        draws = self.__dict__.get("_draws_on")
        if draws is None or draws.generators[0] is not self.np_random:
            draws = self._draws_on = Draws((self.np_random,))
        return draws

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start a new episode: navigator at the start, no obstacles, a new goal."""
        super().reset(seed=seed)
        params = self.params
        if self._batch_of is not params:  # the arena's arrays, kept while params are
            self._batch, self._batch_of = GridBatch(1, params), params
        obs = np.empty(params.n_features, dtype=np.float32)
        reset_arenas(self._batch, _ROW0, self._candidates, self._draws(), params, obs)
        self._placements[:] = 0
        self._done = False
        if not params.decoys:
            self._last_obs = obs
            return obs, {}
        self._last_obs = self._obs()
        return self._last_obs, {"candidates": self.candidates}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Move, let the observer place an obstacle, then check the end conditions."""
        if self._done:
            raise ResetNeededError("call reset() before step() and after an episode ends")
        kind, kernel = type(action), self._kernel
        if not (
            (kind is int or kind is np.int64)
            and 0 <= action < 4
            and kernel is not None
            and kernel[0] is self.params
            and self._rng_of[0] is self._np_random
            and self.opponent is None
        ):
            return self._step(action)
        # The static observer without decoys: one call of the kernel the VecEnv runs,
        # on this arena (the rules of grid_dynamics.step_arenas).
        b, act, out = self._batch, self._act, self._out
        act[0] = action
        obs = np.empty(kernel[3], dtype=np.float32)
        grid_step(
            b.cells,
            b.blocked,
            act,
            self._rng_of[1].rng,
            kernel[1],
            kernel[2],
            kernel[4],
            False,
            out,
            obs,
        )
        outcome, terminated, truncated, _, _ = out.tolist()
        self._last_obs = obs
        if terminated or truncated:
            self._done = True
            info = {"task_outcome": outcome, "is_success": outcome > 0}
            return obs, outcome, terminated != 0.0, truncated != 0.0, info
        return obs, outcome, False, False, {}

    def _step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """:meth:`step` in general (a learning observer, decoys, any valid action); it
        also prepares :meth:`step`'s one-call path (for the static observer without
        decoys), which the next steps take."""
        action = _as_action(action, self.action_space)
        params = self.params
        if self.opponent is None and not params.decoys:
            self._kernel = (params, *kernel_params(params), params.n_features, params.observer_p)
            draws = self._draws()
            kernel_rng(draws)  # its GeneratorForm, kept on it
            self._rng_of = (self.np_random, draws._kernel_form)
        else:
            self._kernel = None
        opponent = self.opponent
        predictor = None
        if opponent is not None:
            opponent.observe(self._last_obs, action)
            predictor = opponent.predict if opponent.ready else None
        before = self._batch.obstacles[0].copy() if self.params.decoys else None
        result = step_arenas(
            self._batch,
            np.array([action], dtype=np.int64),
            self.params,
            self._draws(),
            predictor,
            learning=opponent is not None,
        )
        self._placements += (result.model_placements[0], result.fallback_placements[0])
        self._last_obs = result.obs[0]
        outcome = float(result.outcome[0])
        terminated, truncated = bool(result.terminated[0]), bool(result.truncated[0])
        info: dict[str, Any] = {}
        if before is not None:  # what a recogniser that watches the observer knows
            ys, xs = np.nonzero(self._batch.obstacles[0] & ~before)
            info["new_obstacles"] = tuple((int(x), int(y)) for x, y in zip(xs, ys, strict=True))
        if terminated or truncated:
            info |= {"task_outcome": outcome, "is_success": outcome > 0}
            if opponent is not None:
                info["opponent"] = self._end_opponent_episode(opponent)
        self._done = terminated or truncated
        return self._last_obs, outcome, terminated, truncated, info

    @property
    def _avoided_goal(self) -> Cell | None:
        return self.goal if self.params.observer_avoids_goal else None

    def _end_opponent_episode(self, opponent: Opponent) -> dict[str, Any]:
        """The opponent's report for this episode, then its refit (when due)."""
        model, fallback = (int(v) for v in self._placements)
        report = {
            **opponent.status(),
            "model_placements": model,
            "fallback_placements": fallback,
            "fallback": fallback > 0,
        }
        opponent.end_episodes(1, self.np_random)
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
        if cell in self.decoys:
            return "D"
        return "#" if cell in self.obstacles else "."

    def _render_ansi(self) -> str:
        rows = range(self.params.height)
        cols = range(self.params.width)
        return "\n".join("".join(self._symbol((x, y)) for x in cols) for y in rows) + "\n"

    def _render_rgb(self) -> np.ndarray:
        colours = {".": (245, 245, 245), "#": (60, 60, 60), "G": (40, 170, 70), "N": (40, 90, 220)}
        colours["D"] = (230, 160, 40)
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
