"""Sharks and Minnows: the pure dynamics, the gym.Env shell and the batched VecEnv."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from stable_baselines3.common.vec_env import VecMonitor

import sadrl  # noqa: F401  (registers the envs)
from sadrl.envs.sam_dynamics import (
    SamParams,
    action_to_controls,
    dubins_step,
    initial_state,
    observe,
    pursuit_turn,
    reset_state,
    step_state,
)
from sadrl.envs.sharks_minnows import SharksAndMinnowsEnv, SharksAndMinnowsVecEnv
from sadrl.errors import InvalidActionError, InvalidParameterError, UnknownNameError
from sadrl.experiments.sam.figures import plot_trajectory

P = SamParams()


def arena(minnow, m_heading, shark, s_heading, params=P):
    """One arena with the bodies placed by hand."""
    s = initial_state(np.array([minnow[1]]), np.array([shark[1]]), params)
    s.minnow_xy[0] = minnow
    s.minnow_heading[0] = m_heading
    s.shark_xy[0] = shark
    s.shark_heading[0] = s_heading
    return s


def fit_circle(xy: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares (Kasa) circle fit: centre and radius."""
    a = np.c_[2 * xy, np.ones(len(xy))]
    b = (xy**2).sum(axis=1)
    (cx, cy, c), *_ = np.linalg.lstsq(a, b, rcond=None)
    return np.array([cx, cy]), math.sqrt(c + cx**2 + cy**2)


@pytest.mark.parametrize(("a0", "a1"), [(1.0, 1.0), (-1.0, -1.0), (0.3, 1.0)])
def test_full_turn_traces_a_circle_of_min_radius(a0: float, a1: float) -> None:
    xy, heading = np.zeros((1, 2)), np.zeros(1)
    points = []
    for _ in range(200):
        speed, turn = action_to_controls(np.array([[a0, a1]]), P)
        xy, heading = dubins_step(xy, heading, speed, turn, P.dt)
        points.append(xy[0].copy())
    centre, radius = fit_circle(np.array(points))
    assert radius == pytest.approx(P.minnow_turn_radius, rel=1e-6)
    assert centre[1] == pytest.approx(math.copysign(P.minnow_turn_radius, a1), abs=1e-6)


def test_speed_bounds_and_clipping() -> None:
    actions = np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, 0.0], [-7.0, 0.0], [9.0, 3.0]])
    speed, turn = action_to_controls(actions, P)
    mid = (P.minnow_v_min + P.minnow_v_max) / 2
    np.testing.assert_allclose(speed, [0.5, 2.0, mid, 0.5, 2.0])
    assert turn[-1] == pytest.approx(2.0 / P.minnow_turn_radius)
    xy, _ = dubins_step(np.zeros((5, 2)), np.zeros(5), speed, np.zeros(5), P.dt)
    np.testing.assert_allclose(np.linalg.norm(xy, axis=1), speed * P.dt)


@pytest.mark.parametrize(
    ("minnow", "heading", "outcome"),
    [
        ((25.0, 49.95), math.pi / 2, -1.0),  # top wall
        ((25.0, 0.05), -math.pi / 2, -1.0),  # bottom wall
        ((0.05, 25.0), math.pi, -1.0),  # left wall
        ((49.95, 25.0), 0.0, 1.0),  # goal wall
    ],
)
def test_wall_rules(minnow, heading, outcome) -> None:
    state = arena(minnow, heading, (40.0, 5.0), 0.0, SamParams(shark_policy="stationary"))
    _, reward, terminated, truncated, got = step_state(state, np.array([[1.0, 0.0]]), P)
    assert terminated[0] and not truncated[0]
    assert got[0] == outcome
    assert reward[0] == pytest.approx(outcome, abs=1e-4)


def test_capture() -> None:
    state = arena((20.0, 25.0), 0.0, (24.3, 25.0), math.pi)
    state, _, terminated, _, outcome = step_state(state, np.array([[1.0, 0.0]]), P)
    assert terminated[0] and outcome[0] == -1.0


def test_pursuit_turns_toward_minnow_within_limit() -> None:
    shark = np.array([[25.0, 25.0]] * 3)
    heading = np.zeros(3)
    targets = np.array([[25.0, 40.0], [25.0, 10.0], [40.0, 25.01]])
    limit = P.shark_max_turn_rate
    turn = pursuit_turn(shark, heading, targets, limit, P.dt)
    assert turn[0] == pytest.approx(limit) and turn[1] == pytest.approx(-limit)
    small = math.atan2(0.01, 15.0) / P.dt  # within the limit: aim exactly
    assert turn[2] == pytest.approx(small)
    # In the full step the shark turns left toward a minnow above it, by at most the limit.
    state = arena((25.0, 45.0), 0.0, (25.0, 25.0), 0.0)
    new, *_ = step_state(state, np.array([[-1.0, 0.0]]), P)
    assert new.shark_heading[0] == pytest.approx(limit * P.dt)
    assert new.shark_xy[0, 0] > 25.0 and new.shark_xy[0, 1] > 25.0


def test_shark_speed_fraction_and_stationary() -> None:
    for fraction in (0.25, 0.5, 1.0):
        params = SamParams(shark_speed_fraction=fraction)
        state = arena((5.0, 25.0), 0.0, (45.0, 25.0), math.pi, params)
        new, *_ = step_state(state, np.array([[0.0, 0.0]]), params)
        moved = np.linalg.norm(new.shark_xy[0] - state.shark_xy[0])
        assert moved == pytest.approx(fraction * P.minnow_v_max * P.dt)
    params = SamParams(shark_policy="stationary")
    state = arena((5.0, 25.0), 0.0, (45.0, 25.0), math.pi, params)
    new, *_ = step_state(state, np.array([[0.0, 0.0]]), params)
    np.testing.assert_array_equal(new.shark_xy, state.shark_xy)


def test_shark_hitting_wall_is_eliminated_and_minnow_plays_on() -> None:
    state = arena((10.0, 10.0), 0.0, (30.0, 49.95), math.pi / 2)
    state, _, terminated, _, _ = step_state(state, np.array([[0.0, 0.0]]), P)
    assert not state.shark_alive[0] and not terminated[0]
    obs = observe(state, P)[0]
    assert obs[8] == 0.0 and obs[9] == 0.0 and obs[10] == 1.0
    where = state.shark_xy.copy()
    state, *_ = step_state(state, np.array([[0.0, 0.0]]), P)
    np.testing.assert_array_equal(state.shark_xy, where)
    # a dead shark catches nobody
    state.minnow_xy[0] = where[0] - [0.0, 1.0]
    _, _, terminated, _, _ = step_state(state, np.array([[-1.0, 0.0]]), P)
    assert not terminated[0]


def test_truncation_at_max_steps_has_outcome_zero() -> None:
    env = SharksAndMinnowsEnv(max_steps=5, shark_policy="stationary")
    env.reset(seed=0)
    for t in range(5):
        _, reward, terminated, truncated, info = env.step(np.array([-1.0, 1.0]))  # tight circle
        assert not terminated
        assert truncated == (t == 4)
    assert info == {"task_outcome": 0.0, "is_success": False}
    assert env.timeout_outcome == 0.0
    assert 0.0 < reward < 1e-4  # just the dense reward


def test_dense_reward_is_small_proximity() -> None:
    env = SharksAndMinnowsEnv()
    env.reset(seed=3)
    _, reward, *_ = env.step(np.array([1.0, 0.0]))
    x = env.state.minnow_xy[0, 0]
    assert reward == pytest.approx(P.dense_reward_scale * x / P.arena_width)
    assert P.dense_reward_scale * P.max_steps < 0.1


def test_observations_in_bounds() -> None:
    venv = SharksAndMinnowsVecEnv(64, seed=1)
    obs = venv.reset()
    rng = np.random.default_rng(0)
    for _ in range(300):
        assert obs.dtype == np.float32 and obs.shape == (64, 12)
        assert np.all(np.abs(obs) <= 1.0)
        obs, _, dones, infos = venv.step(rng.uniform(-1.5, 1.5, (64, 2)))
        for i in np.flatnonzero(dones):
            assert np.all(np.abs(infos[i]["terminal_observation"]) <= 1.0)


def test_batched_matches_single_env() -> None:
    seeds = [11, 22, 33, 44]
    venv = SharksAndMinnowsVecEnv(len(seeds), seed=seeds)
    singles = [SharksAndMinnowsEnv() for _ in seeds]
    obs = venv.reset()
    for i, (env, s) in enumerate(zip(singles, seeds, strict=True)):
        np.testing.assert_array_equal(obs[i], env.reset(seed=s)[0])
    rng = np.random.default_rng(5)
    n_done = 0
    for _ in range(500):
        actions = rng.uniform(-1.0, 1.0, (len(seeds), 2))
        actions[:, 0] = np.abs(actions[:, 0])
        obs, rewards, dones, infos = venv.step(actions)
        for i, env in enumerate(singles):
            o, r, term, trunc, info = env.step(actions[i])
            assert rewards[i] == pytest.approx(r, rel=1e-6)
            assert dones[i] == (term or trunc)
            if dones[i]:
                n_done += 1
                np.testing.assert_array_equal(infos[i]["terminal_observation"], o)
                assert infos[i]["task_outcome"] == info["task_outcome"]
                o, _ = env.reset()
            np.testing.assert_array_equal(obs[i], o)
    assert n_done >= len(seeds)  # auto-reset was exercised


def test_same_seed_same_episode() -> None:
    def rollout(seed: int) -> np.ndarray:
        env = SharksAndMinnowsEnv()
        out = [env.reset(seed=seed)[0]]
        for t in range(50):
            out.append(env.step(np.array([1.0, math.sin(t / 5)]))[0])
        return np.array(out)

    np.testing.assert_array_equal(rollout(7), rollout(7))
    assert not np.array_equal(rollout(7), rollout(8))
    a, b = SharksAndMinnowsVecEnv(8, seed=3), SharksAndMinnowsVecEnv(8, seed=3)
    np.testing.assert_array_equal(a.reset(), b.reset())


def test_gymnasium_and_sb3_checks() -> None:
    made = gym.make("sadrl/SharksAndMinnows-v0", render_mode="rgb_array")
    gym_check_env(made.unwrapped, skip_render_check=False)
    sb3_check_env(SharksAndMinnowsEnv(), warn=True)
    env = gym.make("sadrl/SharksAndMinnows-v0")
    assert env.spec.max_episode_steps is None  # the step limit lives in the env alone
    assert env.unwrapped.max_episode_steps == env.unwrapped.params.max_steps
    env.reset(seed=0)
    env.step(env.action_space.sample())


def test_vecenv_api_and_auto_reset_infos() -> None:
    venv = VecMonitor(SharksAndMinnowsVecEnv(16, seed=0))
    obs = venv.reset()
    assert obs.shape == (16, 12)
    finished = 0
    for _ in range(400):
        obs, rewards, dones, infos = venv.step(np.tile([1.0, 0.0], (16, 1)))
        assert rewards.shape == (16,) and dones.shape == (16,) and len(infos) == 16
        for i in np.flatnonzero(dones):
            info = infos[i]
            keys = {"terminal_observation", "task_outcome", "is_success", "TimeLimit.truncated"}
            assert set(info) >= keys | {"episode"}
            assert info["is_success"] == (info["task_outcome"] == 1.0)
            assert info["TimeLimit.truncated"] is False
            assert obs[i, 0] == pytest.approx(2 * P.spawn_margin / P.arena_width - 1)  # fresh
            finished += 1
    assert finished > 16
    assert venv.get_attr("timeout_outcome") == [0.0] * 16
    assert venv.env_is_wrapped(gym.Wrapper) == [False] * 16


def test_constructor_errors() -> None:
    bad = [
        {"minnow_v_min": 0.0},
        {"minnow_v_max": -1.0},
        {"minnow_v_min": 3.0},
        {"minnow_turn_radius": 0.0},
        {"shark_turn_radius": float("nan")},
        {"capture_radius": 60.0},
        {"shark_speed_fraction": -0.1},
        {"dt": 0.0},
        {"max_steps": 0},
        {"max_steps": 2.5},
        {"arena_width": -5.0},
        {"dense_reward_scale": -1.0},
        {"no_such_parameter": 1},
    ]
    for kwargs in bad:
        with pytest.raises(InvalidParameterError):
            SharksAndMinnowsEnv(**kwargs)
    with pytest.raises(UnknownNameError):
        SamParams(shark_policy="teleporting")
    with pytest.raises(InvalidParameterError):
        SharksAndMinnowsEnv(render_mode="human")
    with pytest.raises(InvalidParameterError):
        SharksAndMinnowsVecEnv(0)
    with pytest.raises(InvalidParameterError):
        SharksAndMinnowsVecEnv(3, seed=[1, 2])


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_raises(bad: float) -> None:
    env = SharksAndMinnowsEnv()
    env.reset(seed=0)
    before = env.state.minnow_xy.copy()
    with pytest.raises(InvalidActionError):
        env.step(np.array([bad, 0.0]))
    np.testing.assert_array_equal(env.state.minnow_xy, before)
    env.step(np.array([0.0, 0.0]))  # still usable
    venv = SharksAndMinnowsVecEnv(4, seed=0)
    venv.reset()
    actions = np.zeros((4, 2))
    actions[2, 1] = bad
    with pytest.raises(InvalidActionError):
        venv.step(actions)


def test_straight_line_minnow_loses_most_of_the_time() -> None:
    n = 400
    state = reset_state([np.random.default_rng(i) for i in range(n)], n, P)
    outcome = np.full(n, np.nan)
    straight = np.tile([1.0, 0.0], (n, 1))
    while np.isnan(outcome).any():
        state, _, terminated, truncated, got = step_state(state, straight, P)
        ended = (terminated | truncated) & np.isnan(outcome)
        outcome[ended] = got[ended]
    wins = np.mean(outcome == 1.0)
    assert 0.05 < wins < 0.45
    assert np.mean(outcome == -1.0) > 0.5


def test_render_and_trajectory_figure() -> None:
    env = SharksAndMinnowsEnv(render_mode="rgb_array")
    env.reset(seed=0)
    minnow, shark = [env.state.minnow_xy[0].copy()], [env.state.shark_xy[0].copy()]
    for _ in range(30):
        env.step(np.array([1.0, 0.2]))
        minnow.append(env.state.minnow_xy[0].copy())
        shark.append(env.state.shark_xy[0].copy())
    img = env.render()
    assert img.dtype == np.uint8 and img.shape == (256, 256, 3)
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 3
    fig = plot_trajectory(np.array(minnow), np.array(shark), outcome=0.0)
    assert fig.axes and len(fig.axes[0].lines) >= 3
    venv = SharksAndMinnowsVecEnv(4, seed=0, render_mode="rgb_array")
    venv.reset()
    assert venv.render().ndim == 3


@pytest.mark.parametrize(
    "action",
    [np.array([0.5 + 1j, 0.0]), np.array([[0.5], [0.0]]), np.array(["a", "b"]), [True, False]],
)
def test_complex_misshapen_or_non_numeric_actions_are_refused(action) -> None:
    from sadrl.envs.sharks_minnows import SharksAndMinnowsEnv
    from sadrl.errors import InvalidActionError

    env = SharksAndMinnowsEnv()
    env.reset(seed=0)
    with pytest.raises(InvalidActionError):
        env.step(action)
    env.step(np.array([0.5, 0.0], dtype=np.float32))  # a good one still works
