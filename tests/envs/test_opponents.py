"""The learning opponents of both envs: decision rules on scripted histories, fallback."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from grid_rules import block_choice

import sadrl  # noqa: F401  (registers the envs)
from sadrl.adversaries import make_opponent
from sadrl.envs.grid_world import GOAL_FEATURES, GridParams
from sadrl.envs.sam_dynamics import (
    SamParams,
    initial_state,
    observe,
    predicted_position,
    rolled_position,
    step_state,
)
from sadrl.envs.sharks_minnows import SharksAndMinnowsEnv, SharksAndMinnowsVecEnv
from sadrl.errors import InvalidParameterError

DOWN, RIGHT = 1, 3
P = GridParams()
AGW, SAM = "sadrl/AdversarialGridWorld-v0", "sadrl/SharksAndMinnows-v0"


def _sam_opponent(**spec):
    return make_opponent(SAM, **{"min_samples": 50, **spec})


def test_block_choice_blocks_the_predicted_cell_or_a_free_neighbour():
    rng = np.random.default_rng(0)
    assert block_choice((4, 4), (9, 9), set(), RIGHT, P, rng) == (5, 4)
    # the predicted cell holds an obstacle: a random free neighbour, never the goal
    cell = block_choice((4, 4), (4, 3), {(5, 4)}, RIGHT, P, rng)
    assert cell in {(3, 4), (4, 5)}
    assert block_choice((0, 0), (9, 9), {(1, 0), (0, 1)}, RIGHT, P, rng) is None


def _grid(view=None, **kw):
    opponent = make_opponent(AGW, min_samples=30, view=view)
    return gym.make(AGW, observer_rule="surrogate", opponent=opponent, **kw)


def _play(env, action, seed):
    env.reset(seed=seed)
    while True:
        _, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return info


def test_grid_observer_falls_back_until_fitted_and_says_so():
    env = _grid()
    info = _play(env, DOWN, seed=0)
    assert info["opponent"]["fallback"] and not info["opponent"]["fitted"]
    assert info["opponent"]["model_placements"] == 0
    while not env.unwrapped.opponent.ready:
        _play(env, DOWN, seed=1)
    info = _play(env, DOWN, seed=2)
    assert info["opponent"]["fitted"] and not info["opponent"]["fallback"]


def test_grid_observer_blocks_the_move_its_model_predicts():
    env = _grid(observer_p=1.0)  # places every step
    while not env.unwrapped.opponent.ready:
        _play(env, DOWN, seed=3)  # a navigator that always goes down
    env.reset(seed=4)
    env.step(DOWN)  # (0, 0) -> (0, 1); the model says "down next": block (0, 2)
    assert env.unwrapped.nav == (0, 1)
    assert env.unwrapped.obstacles == {(0, 2)}
    # the static observer would have placed at random: its history is shorter than warm-up
    static = gym.make("sadrl/AdversarialGridWorld-v0", observer_p=1.0)
    static.reset(seed=4)
    static.step(DOWN)
    assert static.unwrapped.obstacles != {(0, 2)}


def test_grid_opponent_memory_survives_reset_and_forget_clears_it():
    env = _grid()
    _play(env, DOWN, seed=0)
    seen = env.unwrapped.opponent.n_samples
    assert seen > 0
    env.reset(seed=1)
    assert env.unwrapped.opponent.n_samples == seen
    env.unwrapped.opponent.forget()
    assert env.unwrapped.opponent.n_samples == 0


def test_grid_surrogate_observer_is_deterministic():
    def outcomes():
        env = _grid()
        return [_play(env, a, seed=s)["task_outcome"] for s, a in enumerate([DOWN, RIGHT] * 8)]

    assert outcomes() == outcomes()


def test_bad_opponent_settings_are_named_errors():
    with pytest.raises(InvalidParameterError, match="memory"):
        make_opponent(AGW, memory=0)
    with pytest.raises(InvalidParameterError, match="unknown opponent setting"):
        make_opponent(AGW, refits=3)
    with pytest.raises(InvalidParameterError, match="needs an opponent"):
        gym.make(AGW, observer_rule="surrogate")
    with pytest.raises(InvalidParameterError, match="does not learn"):
        gym.make(AGW, opponent=make_opponent(AGW))
    with pytest.raises(InvalidParameterError, match="lacks the Opponent interface"):
        gym.make(AGW, observer_rule="surrogate", opponent=object())
    with pytest.raises(InvalidParameterError, match="needs an opponent"):
        SharksAndMinnowsEnv(shark_policy="rollout")
    with pytest.raises(InvalidParameterError, match="full observation"):
        make_opponent(SAM, view="goal-blind")
    with pytest.raises(InvalidParameterError, match="shark_lead_steps"):
        SamParams(shark_lead_steps=0)


def test_predicted_position_by_hand():
    params = SamParams()
    state = initial_state(np.array([25.0, 25.0]), np.array([10.0, 10.0]), params)
    actions = np.array([[1.0, 0.0], [1.0, 1.0]])  # full speed straight; full speed, full left
    xy = predicted_position(state, actions, params, steps=20)  # 2 s ahead
    np.testing.assert_allclose(xy[0], [1.0 + 2.0 * 2.0, 25.0])
    # speed 2, turn rate 2 / r_min(2) = 1 rad/s: a circle of radius 2 for 2 rad
    np.testing.assert_allclose(xy[1], [1.0 + 2 * math.sin(2.0), 25.0 + 2 * (1 - math.cos(2.0))])


def test_shark_steers_toward_the_target_it_is_given():
    params = SamParams()
    state = initial_state(np.array([25.0]), np.array([25.0]), params)  # minnow dead ahead
    hold = np.array([[1.0, 0.0]])
    pursuit, *_ = step_state(state, hold, params)
    assert pursuit.shark_heading[0] == pytest.approx(-math.pi)  # no turn needed
    led, *_ = step_state(state, hold, params, shark_target=np.array([[40.0, 40.0]]))
    # pointing left, the target up-left: a clockwise (negative) turn, at the full rate
    turned = (led.shark_heading[0] - math.pi) % (2 * math.pi) - 2 * math.pi
    assert turned == pytest.approx(-params.shark_max_turn_rate * params.dt)


def _warm_vec(n=8, action=(1.0, 0.5), **kw):
    venv = SharksAndMinnowsVecEnv(
        n, seed=0, shark_policy="surrogate", opponent=_sam_opponent(refit_every=1), **kw
    )
    obs = venv.reset()
    first = None
    while venv.shark is None or not venv.shark.opponent.ready:
        obs, _, dones, infos = venv.step(np.tile(action, (n, 1)))
        for i in np.flatnonzero(dones):
            first = first or infos[i]["opponent"]
    return venv, obs, first


def test_learning_shark_falls_back_first_and_then_aims_at_the_predicted_position():
    action = np.array([1.0, 0.5])
    venv, obs, first = _warm_vec(action=action)
    assert first["fallback"] and not first["fitted"]
    state = venv.state
    target = venv.shark.target(state, obs, np.tile(action, (8, 1)), venv.params)
    # the model of a constant minnow predicts that constant: the target is its arc
    expected = predicted_position(state, np.tile(action, (8, 1)), venv.params, 20)
    np.testing.assert_allclose(target, expected, atol=1e-5)


def test_learning_shark_single_env_reports_and_is_deterministic():
    def wins():
        env = SharksAndMinnowsEnv(shark_policy="surrogate", opponent=_sam_opponent())
        out = []
        for seed in range(6):
            env.reset(seed=seed)
            while True:
                _, _, term, trunc, info = env.step(np.array([1.0, 0.0]))
                if term or trunc:
                    out.append((info["task_outcome"], info["opponent"]["fallback"]))
                    break
        return out

    first = wins()
    assert first == wins()
    assert first[0][1] is True and first[-1][1] is False  # fitted after the first episodes


def test_lead_shark_aims_at_a_straight_full_speed_minnow():
    params = SamParams(shark_policy="lead")
    state = initial_state(np.array([25.0]), np.array([40.0]), params)
    hold = np.array([[0.0, 0.0]])
    got, *_ = step_state(state, hold, params)
    aimed, *_ = step_state(
        state, hold, SamParams(), shark_target=np.array([[1.0 + 2.0 * 2.0, 25.0]])
    )
    np.testing.assert_allclose(got.shark_heading, aimed.shark_heading)


def test_learning_shark_learns_only_from_watched_arenas():
    venv = SharksAndMinnowsVecEnv(4, seed=0, shark_policy="surrogate", opponent=_sam_opponent())
    venv.reset()
    venv.watch(np.array([True, False, True, False]))
    for _ in range(5):
        venv.step(np.tile([1.0, 0.0], (4, 1)))
    assert venv.shark.opponent.n_samples == 2 * 5
    venv.watch(None)
    venv.step(np.tile([1.0, 0.0], (4, 1)))
    assert venv.shark.opponent.n_samples == 2 * 5 + 4


def test_grid_observer_models_a_goal_blind_view_by_default():
    env, full = _grid(), _grid(view="full")
    for e in (env, full):
        e.reset(seed=0)
        e.step(RIGHT)
    assert env.unwrapped.opponent._x.shape[1] == 13 - len(GOAL_FEATURES)
    assert full.unwrapped.opponent._x.shape[1] == 13
    # what the goal-blind observer remembers does not change when only the goal moves
    seen = []
    for goal in ((9, 9), (5, 8)):
        env = _grid()
        env.reset(seed=0)
        env.unwrapped.goal = goal
        env.unwrapped._last_obs = env.unwrapped._obs()
        env.step(RIGHT)
        seen.append(env.unwrapped.opponent._x[:1].copy())
    np.testing.assert_array_equal(seen[0], seen[1])
    with pytest.raises(InvalidParameterError, match="opponent view"):
        _grid(view="psychic")


def test_rollout_of_a_constant_policy_is_the_one_arc_prediction():
    params = SamParams()
    state = initial_state(np.array([10.0, 30.0]), np.array([40.0, 20.0]), params)
    action = np.array([[0.4, -0.6], [1.0, 0.3]])
    rolled = rolled_position(state, lambda obs: action[: len(obs)], params, 20)
    np.testing.assert_allclose(rolled, predicted_position(state, action, params, 20), atol=1e-9)


def test_rollout_feeds_the_policy_the_rolled_observations():
    params = SamParams()
    state = initial_state(np.array([25.0]), np.array([25.0]), params)
    seen = []

    def policy(obs):
        seen.append(obs[0, :2].copy())
        return np.array([[1.0, 1.0]])  # full speed, hard left turn

    rolled_position(state, policy, params, 5)
    assert len(seen) == 5
    assert np.all(np.abs(np.diff(np.array(seen), axis=0)).sum(axis=1) > 0)  # it moves
    np.testing.assert_allclose(seen[0], observe(state, params)[0, :2])


def test_rollout_shark_learns_and_aims_at_the_rolled_position():
    action = np.array([1.0, 0.5])
    venv = SharksAndMinnowsVecEnv(
        8,
        seed=0,
        shark_policy="rollout",
        opponent=_sam_opponent(refit_every=1),
        shark_lead_steps=10,
    )
    obs = venv.reset()
    while venv.shark is None or not venv.shark.opponent.ready:
        obs, *_ = venv.step(np.tile(action, (8, 1)))
    target = venv.shark.target(venv.state, obs, np.tile(action, (8, 1)), venv.params)
    expected = predicted_position(venv.state, np.tile(action, (8, 1)), venv.params, 10)
    np.testing.assert_allclose(target, expected, atol=1e-4)


def test_a_curriculum_may_switch_the_batched_shark_to_a_learning_one():
    venv = SharksAndMinnowsVecEnv(2, seed=0, opponent=_sam_opponent(min_samples=10))
    venv.reset()
    venv.step(np.tile([1.0, 0.0], (2, 1)))
    assert venv.shark is None  # the pursuit shark learns nothing
    venv.set_params(shark_policy="surrogate")
    venv.step(np.tile([1.0, 0.0], (2, 1)))
    assert venv.shark is not None and venv.shark.opponent.n_samples == 2
    with pytest.raises(InvalidParameterError, match="needs an opponent"):
        SharksAndMinnowsVecEnv(2, seed=0).set_params(shark_policy="rollout")


def test_old_opponent_arguments_say_where_the_settings_went():
    for env_id in (AGW, SAM):
        with pytest.raises(InvalidParameterError, match="make_opponent"):
            gym.make(env_id, opponent_min_samples=30)
