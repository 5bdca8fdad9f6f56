"""Tests for the Adversarial Grid World: the rules (on the cell-at-a-time oracle in
``grid_rules``, which the env replays exactly), the env shell, rendering."""

from __future__ import annotations

from collections import deque

import gymnasium as gym
import numpy as np
import pytest
from grid_rules import (
    RuleGridWorld,
    free_cells,
    is_blocked,
    move,
    observation,
    observer_choice,
    predict_action,
    sample_goal,
    walled_in,
)
from gymnasium.utils.env_checker import check_env as gym_check_env
from gymnasium.utils.seeding import np_random
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import sadrl  # noqa: F401  (registers the environments)
from sadrl.adversaries import make_opponent
from sadrl.envs.grid_world import (
    DELTAS,
    AdversarialGridWorldEnv,
    GridParams,
    goal_candidates,
    save_gif,
)
from sadrl.errors import InvalidActionError, InvalidParameterError

ENV_ID = "sadrl/AdversarialGridWorld-v0"
UP, DOWN, LEFT, RIGHT = 0, 1, 2, 3
P = GridParams()
FAR_GOAL = (9, 9)


def rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


def rollout(env: gym.Env, seed: int, actions: list[int]) -> list[tuple]:
    obs, _ = env.reset(seed=seed)
    out: list[tuple] = [(obs.tolist(),)]
    for a in actions:
        obs, reward, terminated, truncated, _ = env.step(a)
        out.append((obs.tolist(), reward, terminated, truncated))
        if terminated or truncated:
            obs, _ = env.reset()
            out.append((obs.tolist(),))
    return out


# --- checkers and determinism ---------------------------------------------------------


@pytest.mark.parametrize("render_mode", [None, "ansi", "rgb_array"])
def test_gymnasium_check_env(render_mode: str | None) -> None:
    gym_check_env(gym.make(ENV_ID, render_mode=render_mode).unwrapped, skip_render_check=False)


def test_sb3_check_env() -> None:
    sb3_check_env(gym.make(ENV_ID).unwrapped, warn=True)
    sb3_check_env(AdversarialGridWorldEnv(observer_p=1.0, observer_rule="random"), warn=True)


def test_same_seed_same_episodes() -> None:
    actions = [int(a) for a in rng(1).integers(4, size=400)]
    runs = [rollout(gym.make(ENV_ID), 123, actions) for _ in range(2)]
    assert runs[0] == runs[1]
    assert rollout(gym.make(ENV_ID), 124, actions) != runs[0]


def test_goal_is_uniform_over_far_cells() -> None:
    cells = goal_candidates(P)
    assert len(cells) == 45 and all(x + y >= 10 for x, y in cells)
    env = AdversarialGridWorldEnv()
    seen = set()
    for seed in range(1000):
        env.reset(seed=seed)
        seen.add(env.goal)
    assert seen == set(cells)
    small = GridParams(width=3, height=3, min_goal_distance=4)
    assert sample_goal(small, rng()) == (2, 2)


# --- pure dynamics --------------------------------------------------------------------


def test_move_in_open_space() -> None:
    assert move((4, 4), UP, set(), P) == (4, 3)
    assert move((4, 4), DOWN, set(), P) == (4, 5)
    assert move((4, 4), LEFT, set(), P) == (3, 4)
    assert move((4, 4), RIGHT, set(), P) == (5, 4)


def test_move_into_walls_and_obstacles_stays() -> None:
    assert move((0, 0), UP, set(), P) == (0, 0)
    assert move((0, 0), LEFT, set(), P) == (0, 0)
    assert move((9, 9), DOWN, set(), P) == (9, 9)
    assert move((9, 9), RIGHT, set(), P) == (9, 9)
    assert move((4, 4), RIGHT, {(5, 4)}, P) == (4, 4)
    assert move((4, 4), UP, {(5, 4)}, P) == (4, 3)
    with pytest.raises(InvalidActionError):
        move((4, 4), 4, set(), P)


def test_walled_in() -> None:
    assert walled_in((0, 0), {(1, 0), (0, 1)}, P)
    assert not walled_in((0, 0), {(1, 0)}, P)
    assert walled_in((4, 4), {(4, 3), (4, 5), (3, 4), (5, 4)}, P)
    assert not walled_in((4, 4), {(4, 3), (4, 5), (3, 4), (5, 5)}, P)


def test_predict_action_counts_window_and_breaks_ties_by_recency() -> None:
    assert predict_action([RIGHT, RIGHT, DOWN], 8) == RIGHT
    assert predict_action([RIGHT, DOWN, RIGHT, DOWN], 8) == DOWN  # tie: DOWN came last
    assert predict_action([DOWN, RIGHT, DOWN, RIGHT], 8) == RIGHT
    # only the last 3 count: UP, UP, LEFT
    assert predict_action([RIGHT] * 5 + [UP, UP, LEFT], 3) == UP


def test_observer_blocks_predicted_cell() -> None:
    history = [RIGHT, RIGHT, DOWN, RIGHT, DOWN, RIGHT]
    assert observer_choice((4, 4), FAR_GOAL, set(), history, P, rng()) == (5, 4)
    tied = [RIGHT, DOWN, RIGHT, DOWN, RIGHT, DOWN]  # 3 each, DOWN most recent
    assert observer_choice((4, 4), FAR_GOAL, set(), tied, P, rng()) == (4, 5)
    window = [DOWN] * 10 + [LEFT] * 8  # only the last 8 moves count
    assert observer_choice((4, 4), FAR_GOAL, set(), window, P, rng()) == (3, 4)


@pytest.mark.parametrize(
    ("nav", "obstacles", "goal"),
    [
        ((9, 4), set(), FAR_GOAL),  # predicted cell is a wall
        ((4, 4), {(5, 4)}, FAR_GOAL),  # predicted cell already holds an obstacle
        ((4, 4), set(), (5, 4)),  # predicted cell is the goal
    ],
)
def test_observer_falls_back_to_a_free_neighbour(nav, obstacles, goal) -> None:
    history = [RIGHT] * 6
    neighbours = {(nav[0] + dx, nav[1] + dy) for dx, dy in DELTAS}
    allowed = {c for c in neighbours if not is_blocked(c, obstacles, P) and c != goal}
    picks = {observer_choice(nav, goal, obstacles, history, P, rng(s)) for s in range(200)}
    assert picks == allowed


def test_observer_returns_none_when_nothing_is_free() -> None:
    obstacles = {(4, 3), (4, 5), (3, 4)}
    assert observer_choice((4, 4), (5, 4), obstacles, [RIGHT] * 6, P, rng()) is None
    tiny = GridParams(width=2, height=2, min_goal_distance=2, observer_warmup=5)
    assert observer_choice((0, 0), (1, 1), {(1, 0), (0, 1)}, [], tiny, rng()) is None


def test_observer_places_at_random_during_warmup() -> None:
    history = [RIGHT] * (P.observer_warmup - 1)
    picks = [observer_choice((0, 0), FAR_GOAL, set(), history, P, rng(s)) for s in range(500)]
    assert len(set(picks)) > 60  # spread over the grid, not just next to the navigator
    assert (1, 0) in picks and any(x + y > 5 for x, y in picks)
    assert observer_choice((0, 0), FAR_GOAL, set(), [*history, RIGHT], P, rng()) == (1, 0)


@pytest.mark.parametrize("rule", ["predictive", "random"])
def test_observer_never_uses_navigator_goal_or_obstacles(rule: str) -> None:
    params = GridParams(width=4, height=4, min_goal_distance=5, observer_rule=rule)
    gen = rng(3)
    for _ in range(300):
        nav, goal = (int(gen.integers(4)), int(gen.integers(4))), (3, 3)
        obstacles = {(int(gen.integers(4)), int(gen.integers(4))) for _ in range(5)} - {nav, goal}
        history = [int(a) for a in gen.integers(4, size=int(gen.integers(12)))]
        cell = observer_choice(nav, goal, obstacles, history, params, gen)
        if cell is None:
            assert rule == "predictive" or not free_cells(nav, goal, obstacles, params)
        else:
            assert cell not in obstacles and cell not in {nav, goal}
            assert not is_blocked(cell, obstacles, params)


def test_observation_values_at_reset() -> None:
    env = AdversarialGridWorldEnv()
    env.reset(seed=0)
    env.goal = FAR_GOAL
    obs = observation(env.nav, env.goal, env.obstacles, env.steps, env.params)
    # x, y, gx, gy, dx, dy, up, down, left, right, ring (5 of 8 are walls), distance, time
    expected = [-1, -1, 1, 1, 1, 1, 1, -1, 1, -1, 2 * 5 / 8 - 1, 1, -1]
    np.testing.assert_allclose(obs, expected, atol=1e-6)
    assert obs.dtype == np.float32 and obs.shape == (13,)


def test_observation_mid_grid() -> None:
    obs = observation((3, 6), (9, 2), {(3, 5), (4, 7)}, 25, P)
    expected = [2 * 3 / 9 - 1, 2 * 6 / 9 - 1, 1, 2 * 2 / 9 - 1, 6 / 9, -4 / 9]
    expected += [1, -1, -1, -1, 2 * 2 / 8 - 1, 2 * 10 / 18 - 1, 2 * 0.25 - 1]
    np.testing.assert_allclose(obs, expected, atol=1e-6)


def test_observations_stay_in_bounds() -> None:
    env = AdversarialGridWorldEnv(observer_p=0.5)
    gen = rng(5)
    obs, _ = env.reset(seed=5)
    for _ in range(3000):
        assert env.observation_space.contains(obs)
        obs, _, terminated, truncated, _ = env.step(int(gen.integers(4)))
        if terminated or truncated:
            obs, _ = env.reset()


# --- episode rules --------------------------------------------------------------------


def test_reaching_the_goal_ends_with_plus_one() -> None:
    env = AdversarialGridWorldEnv(observer_p=0.0)
    env.reset(seed=0)
    env.goal = (1, 0)
    _, reward, terminated, truncated, info = env.step(RIGHT)
    assert (reward, terminated, truncated) == (1.0, True, False)
    assert info == {"task_outcome": 1.0, "is_success": True}


def test_walled_in_ends_early_with_minus_one() -> None:
    env = AdversarialGridWorldEnv(observer_p=1.0, observer_warmup=0)
    env.reset(seed=0)
    env.obstacles = {(1, 0)}
    # UP hits the wall; the predicted cell is a wall, so the observer takes (0, 1)
    _, reward, terminated, truncated, info = env.step(UP)
    assert env.obstacles == {(1, 0), (0, 1)}
    assert (reward, terminated, truncated) == (-1.0, True, False)
    assert info["task_outcome"] == -1.0 and info["is_success"] is False
    assert env.steps == 1 < env.params.max_steps


def test_observer_sees_this_steps_action() -> None:
    env = AdversarialGridWorldEnv(observer_p=1.0, observer_warmup=1)
    env.reset(seed=0)
    env.goal = FAR_GOAL
    _, reward, terminated, truncated, info = env.step(RIGHT)
    assert env.nav == (1, 0) and env.obstacles == {(2, 0)}
    assert (reward, terminated, truncated, info) == (0.0, False, False, {})


def test_truncation_at_max_steps() -> None:
    env = AdversarialGridWorldEnv(observer_p=0.0, max_steps=5)
    env.reset(seed=0)
    for _ in range(4):
        _, reward, terminated, truncated, info = env.step(UP)
        assert (reward, terminated, truncated, info) == (0.0, False, False, {})
    obs, reward, terminated, truncated, info = env.step(UP)
    assert (reward, terminated, truncated) == (-1.0, False, True)
    assert info == {"task_outcome": -1.0, "is_success": False}
    assert obs[-1] == pytest.approx(1.0)
    assert env.timeout_outcome == -1.0


def test_registered_env_truncates_at_100_with_outcome() -> None:
    env = gym.make(ENV_ID, observer_p=0.0)
    env.reset(seed=0)
    for t in range(1, 101):
        _, reward, terminated, truncated, info = env.step(LEFT)
        if t < 100:
            assert not (terminated or truncated) and reward == 0.0 and "task_outcome" not in info
    assert truncated and not terminated and reward == -1.0
    assert info["task_outcome"] == -1.0 and info["is_success"] is False


# --- arguments and actions ------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs",
    [
        {"width": 1},
        {"height": 0},
        {"width": 5.0},
        {"height": True},
        {"observer_p": -0.1},
        {"observer_p": 1.5},
        {"observer_p": float("nan")},
        {"observer_p": "high"},
        {"min_goal_distance": 19},
        {"width": 3, "height": 3, "min_goal_distance": 5},
        {"min_goal_distance": 0},
        {"observer_rule": "psychic"},
        {"max_steps": 0},
        {"observer_window": 0},
        {"observer_warmup": -1},
        {"render_mode": "human"},
        {"no_such_argument": 1},
    ],
)
def test_bad_arguments_raise(kwargs: dict) -> None:
    with pytest.raises(InvalidParameterError):
        AdversarialGridWorldEnv(**kwargs)


def test_params_are_frozen_and_defaults_match_design() -> None:
    assert (P.width, P.height, P.min_goal_distance, P.observer_p) == (10, 10, 10, 0.15)
    assert (P.observer_warmup, P.observer_window, P.max_steps) == (5, 8, 100)
    assert P.observer_rule == "predictive"
    with pytest.raises(AttributeError):
        P.width = 3  # type: ignore[misc]


@pytest.mark.parametrize("action", [4, -1, 1.5, "up", None])
def test_invalid_action_raises(action) -> None:
    env = AdversarialGridWorldEnv()
    env.reset(seed=0)
    with pytest.raises(InvalidActionError):
        env.step(action)


def test_the_obstacles_read_back_frozen_and_are_set_by_assignment() -> None:
    env = AdversarialGridWorldEnv(observer_p=0.0)
    env.reset(seed=0)
    with pytest.raises(AttributeError):
        env.obstacles.add((1, 1))  # a copy could not change the env: refuse it
    env.obstacles = {(1, 1), (2, 2)}
    assert env.obstacles == {(1, 1), (2, 2)}


def test_numpy_actions_are_accepted() -> None:
    env = AdversarialGridWorldEnv(observer_p=0.0)
    env.reset(seed=0)
    env.step(np.int64(RIGHT))
    env.step(np.array(DOWN))
    assert env.nav == (1, 1)


# --- rendering ------------------------------------------------------------------------


def test_ansi_render() -> None:
    env = AdversarialGridWorldEnv(
        render_mode="ansi", width=3, height=3, min_goal_distance=4, observer_p=0.0
    )
    env.reset(seed=0)
    assert env.render() == "N..\n...\n..G\n"
    env.obstacles = {(1, 1)}
    env.step(RIGHT)
    assert env.render() == ".N.\n.#.\n..G\n"


def test_rgb_render_and_gif(tmp_path) -> None:
    env = AdversarialGridWorldEnv(render_mode="rgb_array", width=6, height=4, min_goal_distance=8)
    env.reset(seed=0)
    frames = [env.render()]
    for a in [RIGHT, RIGHT, DOWN]:
        env.step(a)
        frames.append(env.render())
    frame = frames[0]
    assert frame.shape == (4 * 20, 6 * 20, 3) and frame.dtype == np.uint8
    assert not np.array_equal(frame[10, 10], frame[10, 50])  # navigator vs empty cell
    path = save_gif(frames, tmp_path / "episode.gif", fps=4)
    from PIL import Image

    with Image.open(path) as gif:
        assert gif.n_frames == len(frames)
    with pytest.raises(InvalidParameterError):
        save_gif([], tmp_path / "empty.gif")


def test_render_without_mode_returns_none() -> None:
    env = AdversarialGridWorldEnv()
    env.reset(seed=0)
    with pytest.warns(UserWarning):
        assert env.render() is None


# --- scripted navigators --------------------------------------------------------------


def shortest_path_action(env: AdversarialGridWorldEnv, gen: np.random.Generator) -> int:
    """First move of a BFS path to the goal; a random move if the goal is cut off."""
    parent: dict = {env.nav: None}
    queue = deque([env.nav])
    while queue and env.goal not in parent:
        cell = queue.popleft()
        for a, (dx, dy) in enumerate(DELTAS):
            nxt = (cell[0] + dx, cell[1] + dy)
            if nxt not in parent and not is_blocked(nxt, env.obstacles, env.params):
                parent[nxt] = (cell, a)
                queue.append(nxt)
    if env.goal not in parent:
        return int(gen.integers(4))
    cell = env.goal
    while parent[cell][0] != env.nav:
        cell = parent[cell][0]
    return parent[cell][1]


def success_rate(policy: str, episodes: int, seed: int = 0) -> float:
    env, gen, wins = AdversarialGridWorldEnv(), rng(seed), 0
    for ep in range(episodes):
        env.reset(seed=seed * 10_000 + ep)
        done = False
        while not done:
            a = shortest_path_action(env, gen) if policy == "greedy" else int(gen.integers(4))
            _, _, terminated, truncated, info = env.step(a)
            done = terminated or truncated
        wins += info["is_success"]
    return wins / episodes


def test_greedy_navigator_usually_wins_random_rarely() -> None:
    assert success_rate("greedy", 200) >= 0.9
    assert success_rate("random", 200) <= 0.25


# --- the collapse study's options: no step counter, the goal-blind view --------------


def test_observe_time_false_hides_the_step_counter() -> None:
    hidden = GridParams(observe_time=False)
    for steps in (0, 37, 100):
        shown = observation((2, 3), FAR_GOAL, set(), steps, P)
        blind = observation((2, 3), FAR_GOAL, set(), steps, hidden)
        assert blind[12] == -1.0
        np.testing.assert_array_equal(np.delete(blind, 12), np.delete(shown, 12))
    with pytest.raises(InvalidParameterError, match="observe_time"):
        GridParams(observe_time="no")


def test_goal_blind_view_lacks_every_goal_column() -> None:
    from sadrl.envs.grid_world import GOAL_FEATURES, N_FEATURES, goal_blind

    env = AdversarialGridWorldEnv()
    obs, _ = env.reset(seed=3)
    view = goal_blind(obs[None])
    assert view.shape == (1, N_FEATURES - len(GOAL_FEATURES))
    # moving the goal changes no goal-blind feature, but every goal feature can change
    a = observation((2, 3), (9, 9), {(2, 4)}, 5, P)
    b = observation((2, 3), (9, 5), {(2, 4)}, 5, P)
    np.testing.assert_array_equal(goal_blind(a), goal_blind(b))
    changed = set(np.flatnonzero(a != b))
    assert changed <= set(GOAL_FEATURES) and changed
    with pytest.raises(InvalidParameterError, match="13 features"):
        goal_blind(np.zeros((4, 12)))


def test_scripted_navigators_on_an_open_grid() -> None:
    from sadrl.baselines import NAVIGATORS, GoalwardNavigator, GreedyNavigator, StallNavigator

    env = AdversarialGridWorldEnv(observer_p=0.0)
    for cls in (GreedyNavigator, GoalwardNavigator):
        policy = cls(env.observation_space, seed=1)
        for seed in range(5):
            obs, _ = env.reset(seed=seed)
            distance = abs(env.goal[0]) + abs(env.goal[1])
            steps = 0
            while True:
                obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
                steps += 1
                if terminated or truncated:
                    break
            # with no obstacles, every goal-ward move shortens the path: exactly d steps
            assert info["is_success"] and steps == distance
    stall = StallNavigator(env.observation_space)
    obs, _ = env.reset(seed=0)
    assert all(stall.predict(obs)[0] == 0 for _ in range(3))
    batch = np.stack([obs, obs])
    assert GreedyNavigator(env.observation_space).predict(batch)[0].shape == (2,)
    assert set(NAVIGATORS) == {"uniform random", "greedy path", "goal-ward random", "stall"}


def test_stepping_after_the_end_or_before_reset_raises_reset_needed() -> None:
    from sadrl.errors import ResetNeededError

    env = AdversarialGridWorldEnv(observer_p=0.0, max_steps=3)
    with pytest.raises(ResetNeededError):
        env.step(UP)
    env.reset(seed=0)
    for _ in range(3):
        _, _, _terminated, truncated, _ = env.step(UP)
    assert truncated
    with pytest.raises(ResetNeededError):
        env.step(UP)  # before: scored again as steps 4, 5, ...
    env.reset()
    env.step(UP)


def test_booleans_are_not_actions() -> None:
    env = AdversarialGridWorldEnv()
    env.reset(seed=0)
    for action in (True, np.bool_(False)):
        with pytest.raises(InvalidActionError):
            env.step(action)


def test_observer_strength_places_several_obstacles_per_move() -> None:
    for k in (1, 2, 3):
        env = AdversarialGridWorldEnv(observer_p=1.0, observer_obstacles=k, observer_rule="random")
        env.reset(seed=0)
        env.step(RIGHT)
        assert len(env.obstacles) == k


def test_observer_avoids_the_goal_only_when_told_to() -> None:
    history = [RIGHT] * 6
    goal = (5, 4)  # the predicted cell
    assert observer_choice((4, 4), goal, set(), history, P, rng()) != goal
    assert observer_choice((4, 4), None, set(), history, P, rng()) == goal
    assert goal in free_cells((4, 4), None, set(), P)
    assert goal not in free_cells((4, 4), goal, set(), P)
    env = AdversarialGridWorldEnv(observer_avoids_goal=False)
    assert env._avoided_goal is None
    assert AdversarialGridWorldEnv()._avoided_goal == env.goal


@pytest.mark.parametrize(
    "kwargs",
    [{"observer_obstacles": 0}, {"observer_obstacles": 1.5}, {"observer_avoids_goal": "no"}],
)
def test_bad_observer_strength_raises(kwargs: dict) -> None:
    with pytest.raises(InvalidParameterError):
        AdversarialGridWorldEnv(**kwargs)


REPLAY_CASES = {
    "paper": {},
    "random rule": {"observer_rule": "random"},
    "three obstacles": {"observer_obstacles": 3, "observer_p": 0.5},
    "goal-blind observer": {"observer_avoids_goal": False, "observer_p": 0.6},
    "small, no time": {"width": 6, "height": 5, "min_goal_distance": 5, "observe_time": False},
}


def _replay(kwargs: dict, episodes: int, opponent=None, rule_opponent=None) -> None:
    """The env plays exactly the oracle's episodes: same seed, same actions."""
    env = AdversarialGridWorldEnv(opponent=opponent, **kwargs)
    oracle = RuleGridWorld(env.params, np_random(11)[0], rule_opponent)
    obs, want = env.reset(seed=11)[0], oracle.reset()
    actions = rng(3)
    for _ in range(episodes):
        while True:
            np.testing.assert_array_equal(obs, want)
            a = int(actions.integers(4))
            obs, reward, terminated, truncated, _ = env.step(a)
            want, r, term, trunc = oracle.step(a)
            assert (reward, terminated, truncated) == (r, term, trunc)
            if terminated or truncated:
                np.testing.assert_array_equal(obs, want)
                obs, want = env.reset()[0], oracle.reset()
                break


@pytest.mark.parametrize("case", sorted(REPLAY_CASES))
def test_env_replays_the_rules_episode_by_episode(case: str) -> None:
    _replay(REPLAY_CASES[case], 60)


def test_env_with_a_learning_observer_replays_the_rules() -> None:
    settings = {"min_samples": 30, "refit_every": 2, "memory": 500}
    agw = "sadrl/AdversarialGridWorld-v0"
    env_opp, rule_opp = make_opponent(agw, **settings), make_opponent(agw, **settings)
    _replay({"observer_rule": "surrogate", "observer_p": 0.5}, 40, env_opp, rule_opp)
    assert env_opp.fits > 3 and env_opp.fits == rule_opp.fits
