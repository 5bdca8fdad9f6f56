"""The goal-recognition opponent on scripted grid-world paths, checked against hand counts."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from sadrl.adversaries.goal_recognition import (
    CURVE_COLUMNS,
    SUMMARY_COLUMNS,
    consistent_candidates,
    episode_paths,
    goal_credit,
    recognition_curve,
    summarize_curve,
)
from sadrl.envs.grid_world import (
    DELTAS,
    START,
    AdversarialGridWorldEnv,
    GridParams,
    goal_candidates,
)
from sadrl.errors import InvalidParameterError
from sadrl.runtime.evaluation import PairLog

UP, DOWN, LEFT, RIGHT = 0, 1, 2, 3
CANDIDATES = goal_candidates(GridParams())


def test_action_names_follow_deltas():
    assert DELTAS[UP] == (0, -1) and DELTAS[DOWN] == (0, 1)
    assert DELTAS[LEFT] == (-1, 0) and DELTAS[RIGHT] == (1, 0)


def greedy(nav, goal, t):
    """Straight to the goal: +x to its column, then +y."""
    return RIGHT if nav[0] < goal[0] else DOWN


def record(env, seeds, policy):
    """Play one episode per seed, logging pairs as PairLog would and the true positions."""
    pairs, navs, successes = PairLog(), [], []
    for k, seed in enumerate(seeds):
        obs, _ = env.reset(seed=seed)
        cells, t = [env.unwrapped.nav], 0
        while True:
            action = policy(env.unwrapped.nav, env.unwrapped.goal, t)
            pairs.add([k], [t], obs, np.array([action]))
            obs, _, terminated, truncated, info = env.step(action)
            cells.append(env.unwrapped.nav)
            t += 1
            if terminated or truncated:
                break
        navs.append(np.array(cells))
        successes.append(bool(info["is_success"]))
    return pairs.arrays(), navs, successes


def test_a_straight_path_is_recognised_at_the_end_and_spread_at_the_start():
    env = AdversarialGridWorldEnv(observer_p=0.0)
    (obs, actions, episode, _), navs, _ = record(env, range(6), greedy)
    curve = recognition_curve(obs, actions, episode)
    assert list(curve.columns) == list(CURVE_COLUMNS)
    assert len(curve) == 6 * 11
    end = curve[curve["fraction"] == 1.0]
    assert (end["accuracy"] == 1.0).all() and end["success"].all()
    assert (end["prefix_steps"] == end["steps"]).all()
    goals = [tuple(cells[-1]) for cells in navs]
    assert list(end["steps"]) == [gx + gy for gx, gy in goals]  # straight: T = d(start, goal)
    start = curve[curve["fraction"] == 0.0]
    # 45 candidates; at k = 0 the 9 cells with x + y = 10 share the credit
    assert np.allclose(start["chance"], 1 / 45)
    expected = [1 / 9 if gx + gy == 10 else 0.0 for gx, gy in goals]
    assert np.allclose(start["accuracy"], expected)
    half = curve[curve["fraction"] == 0.5]
    assert list(half["prefix_steps"]) == [(t + 1) // 2 for t in half["steps"]]  # halves up


def test_episode_paths_decode_true_positions_including_blocked_moves():
    script = [LEFT, UP]  # walls at x = 0 and y = 0: the navigator stays at the start

    def policy(nav, goal, t):
        return script[t] if t < len(script) else greedy(nav, goal, t)

    env = AdversarialGridWorldEnv(observer_p=0.0)
    (obs, actions, episode, _), navs, successes = record(env, [3, 4], policy)
    paths = episode_paths(obs, actions, episode)
    assert [p.episode for p in paths] == [0, 1]
    for path, cells, success in zip(paths, navs, successes, strict=True):
        np.testing.assert_array_equal(path.cells, cells)
        assert tuple(path.cells[1]) == tuple(path.cells[2]) == START
        assert path.success is success is True
        assert path.goal == tuple(cells[-1]) and path.steps == len(cells) - 1
    assert not paths[0].cells.flags.writeable


def test_episode_paths_follow_obstacles_and_failures_of_a_random_walker():
    rng = np.random.default_rng(0)
    env = AdversarialGridWorldEnv(observer_p=0.5, observer_rule="random")
    walk = lambda nav, goal, t: int(rng.integers(4))  # noqa: E731
    (obs, actions, episode, _), navs, successes = record(env, range(5), walk)
    paths = episode_paths(obs, actions, episode)
    obstacle_blocks = 0
    for path, cells, success in zip(paths, navs, successes, strict=True):
        np.testing.assert_array_equal(path.cells, cells)
        assert path.success == success
        moves = actions[episode == path.episode]
        for (x, y), nxt, a in zip(cells[:-1], cells[1:], moves, strict=True):
            target = (x + DELTAS[a][0], y + DELTAS[a][1])
            inside = 0 <= target[0] < 10 and 0 <= target[1] < 10
            obstacle_blocks += inside and tuple(nxt) == (x, y)
    assert obstacle_blocks > 0  # the data covers moves blocked by an obstacle, not a wall
    assert not all(successes)
    curve = recognition_curve(obs, actions, episode)
    assert curve["accuracy"].between(0, 1).all() and (curve["chance"] > 0).all()


def test_credit_at_the_start_is_shared_by_the_nearest_candidates():
    credit = goal_credit([START], CANDIDATES)
    diagonal = [i for i, (x, y) in enumerate(CANDIDATES) if x + y == 10]
    assert len(diagonal) == 9
    assert np.allclose(credit[diagonal], 1 / 9)
    assert credit.sum() == pytest.approx(1.0)
    assert np.count_nonzero(credit) == 9


def test_credit_after_three_steps_right():
    # cd(g) = 3 + |gx - 3| - gx: 0 exactly when gx >= 3; of those, the 7 cells
    # (3, 7) ... (9, 1) are nearest (distance 7 from (3, 0))
    credit = goal_credit([(0, 0), (1, 0), (2, 0), (3, 0)], CANDIDATES)
    winners = {CANDIDATES[i] for i in np.flatnonzero(credit)}
    assert winners == {(x, 10 - x) for x in range(3, 10)}
    assert np.allclose(credit[credit > 0], 1 / 7)


def test_cost_difference_comes_before_distance_and_ties_share():
    prefix = [(0, 0), (1, 0), (2, 0), (3, 0)]
    # (1, 1) is nearer (3 steps) but behind: cd = 3 + 3 - 2 = 4; (3, 5): cd = 0
    np.testing.assert_allclose(goal_credit(prefix, [(1, 1), (3, 5)]), [0.0, 1.0])
    # both cd = 0: the nearer (3, 2) wins; (5, 0) and (4, 1) are tied at distance 2
    np.testing.assert_allclose(goal_credit(prefix, [(3, 2), (3, 6)]), [1.0, 0.0])
    np.testing.assert_allclose(goal_credit(prefix, [(5, 0), (4, 1), (9, 9)]), [0.5, 0.5, 0.0])


def test_a_visited_candidate_is_excluded_but_the_current_cell_is_not():
    down = [(0, y) for y in range(10)]
    here = goal_credit([*down, (1, 9)], CANDIDATES)
    assert here[CANDIDATES.index((1, 9))] == 1.0  # cd = 10 + 0 - 10 = 0, distance 0
    past = [*down, (1, 9), (2, 9)]
    mask = consistent_candidates(past, CANDIDATES)
    assert not mask[CANDIDATES.index((1, 9))] and mask.sum() == 44
    credit = goal_credit(past, CANDIDATES)
    assert credit[CANDIDATES.index((1, 9))] == 0.0
    assert credit[CANDIDATES.index((2, 9))] == 1.0
    np.testing.assert_array_equal(goal_credit([(0, 0), (1, 0), (2, 0)], [(1, 0)]), [0.0])


def test_credits_are_a_distribution_over_consistent_candidates():
    rng = np.random.default_rng(1)
    for _ in range(30):
        cells = [START]
        for _ in range(int(rng.integers(0, 25))):
            dx, dy = DELTAS[int(rng.integers(4))]
            x, y = cells[-1][0] + dx, cells[-1][1] + dy
            cells.append((x, y) if 0 <= x < 10 and 0 <= y < 10 else cells[-1])
        credit = goal_credit(cells, CANDIDATES)
        mask = consistent_candidates(cells, CANDIDATES)
        assert ((credit >= 0) & (credit <= 1)).all()
        assert credit.sum() == pytest.approx(1.0)
        assert (credit[~mask] == 0).all()


def test_summary_per_fraction():
    curve = pd.DataFrame(
        {
            "episode": [0, 0, 1, 1],
            "fraction": [0.0, 1.0, 0.0, 1.0],
            "success": [True, True, False, False],
            "accuracy": [0.25, 1.0, 0.75, 0.0],
            "chance": [0.1, 0.5, 0.3, 0.5],
        }
    )
    summary = summarize_curve(curve)
    assert list(summary.columns) == list(SUMMARY_COLUMNS)
    np.testing.assert_allclose(summary["accuracy"], [0.5, 0.5])
    np.testing.assert_allclose(summary["accuracy_success"], [0.25, 1.0])
    np.testing.assert_allclose(summary["chance"], [0.2, 0.5])
    assert list(summary["episodes"]) == [2, 2] and list(summary["successes"]) == [1, 1]
    failed = summarize_curve(curve[curve["episode"] == 1])
    assert failed["accuracy_success"].isna().all()
    with pytest.raises(InvalidParameterError):
        summarize_curve(curve.drop(columns="chance"))


def test_shape_and_alignment_errors_are_named():
    env = AdversarialGridWorldEnv(observer_p=0.0)
    (obs, actions, episode, _), _, _ = record(env, [0, 1], greedy)
    bad_calls = [
        (obs[:, :12], actions, episode),
        (obs[0], actions[:1], episode[:1]),
        (obs, actions[:-1], episode),
        (obs, actions, episode[:-1]),
        (obs, np.where(actions == RIGHT, 4, actions), episode),
        (obs, actions + 0.5, episode),
        (obs[:0], actions[:0], episode[:0]),
        (obs, actions, np.r_[episode[1:], episode[:1]]),  # episode 0 split in two
        (obs[::-1], actions[::-1], episode[::-1]),  # steps out of order
    ]
    for args in bad_calls:
        with pytest.raises(InvalidParameterError):
            episode_paths(*args)
    with pytest.raises(InvalidParameterError):  # 10x10 observations read as a 7-wide grid
        episode_paths(obs, actions, episode, GridParams(width=7))
    for fractions in [(), (1.5,), (float("nan"),)]:
        with pytest.raises(InvalidParameterError):
            recognition_curve(obs, actions, episode, fractions=fractions)
    for prefix in [[], [1, 2], [(0.5, 0)]]:
        with pytest.raises(InvalidParameterError):
            goal_credit(prefix, CANDIDATES)
