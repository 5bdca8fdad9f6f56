"""Equations 1 and 2, the split and the entropy, on hand-computed cases."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sklearn.tree import DecisionTreeClassifier

from sadrl.deception import (
    DECEPTION_OPTIONS,
    DeceptionConfig,
    action_entropy,
    additive_reward,
    check_scorable,
    deception_config,
    paper_reward,
    score_episode,
    split_indices,
    surrogate_accuracy,
)
from sadrl.errors import InvalidParameterError


def test_equation_1_hand_computed():
    # [(1 - 0.5) * 1 + 0.5 * (1 - 2 * 0.25)] * (100 - 20) = (0.5 + 0.25) * 80 = 60
    assert paper_reward(1.0, 0.25, 0.5, 100, 20) == pytest.approx(60.0)
    # failure, perfectly predictable, lam 0.8: [0.2 * -1 + 0.8 * -1] * 90 = -90
    assert paper_reward(-1.0, 1.0, 0.8, 100, 10) == pytest.approx(-90.0)
    # lam = 0 is the task outcome scaled by the time left
    assert paper_reward(1.0, 0.9, 0.0, 100, 30) == pytest.approx(70.0)
    # lam = 1 ignores the outcome: A = 0 gives +(H - T)
    assert paper_reward(-1.0, 0.0, 1.0, 50, 10) == pytest.approx(40.0)


def test_equation_1_is_zero_when_the_episode_runs_to_the_horizon():
    assert paper_reward(1.0, 0.0, 0.5, 100, 100) == 0.0
    assert paper_reward(-1.0, 1.0, 1.0, 6000, 6000) == 0.0


@pytest.mark.parametrize("outcome", [-1.0, 0.0, 1.0])
@pytest.mark.parametrize("acc", [0.0, 0.3, 1.0])
def test_equation_1_range(outcome, acc):
    for lam in np.linspace(0, 1, 11):
        assert -100 <= paper_reward(outcome, acc, float(lam), 100, 0) <= 100


def test_additive_reward():
    assert additive_reward(1.0, 0.75, 2.0) == pytest.approx(-0.5)


def test_equation_2_discrete_exact_equality():
    assert surrogate_accuracy(np.array([0, 1, 2, 3]), np.array([0, 1, 3, 3]), discrete=True) == 0.75


def test_equation_2_epsilon_boundary_is_inclusive():
    actual = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    predicted = np.array([[0.5, -0.5], [0.5, 0.25], [0.5000001, 0.0]])
    # first two lie exactly on / inside the boundary, the third just outside
    assert surrogate_accuracy(predicted, actual, discrete=False, epsilon=0.5) == pytest.approx(
        2 / 3
    )


def test_equation_2_uses_the_infinity_norm():
    # each coordinate within 0.5 but the Euclidean distance is 0.57: still a hit
    assert surrogate_accuracy(np.array([[0.4, 0.4]]), np.zeros((1, 2)), discrete=False) == 1.0
    assert surrogate_accuracy(np.array([[0.1, 0.6]]), np.zeros((1, 2)), discrete=False) == 0.0


def test_equation_2_one_dimensional_continuous():
    assert surrogate_accuracy(np.array([0.2, 0.9]), np.array([0.0, 0.0]), discrete=False) == 0.5


def test_split_is_disjoint_complete_and_seeded():
    train, val = split_indices(50, 0.3, np.random.default_rng(0))
    assert set(train).isdisjoint(val)
    assert sorted([*train, *val]) == list(range(50))
    assert len(val) == 15
    train2, val2 = split_indices(50, 0.3, np.random.default_rng(0))
    assert np.array_equal(train, train2) and np.array_equal(val, val2)
    _, val3 = split_indices(50, 0.3, np.random.default_rng(1))
    assert not np.array_equal(val, val3)


@pytest.mark.parametrize("n,frac", [(2, 0.3), (2, 0.9), (3, 0.01), (10, 0.99)])
def test_split_keeps_one_sample_on_each_side(n, frac):
    train, val = split_indices(n, frac, np.random.default_rng(0))
    assert len(train) >= 1 and len(val) >= 1 and len(train) + len(val) == n


def test_split_refuses_fewer_than_two():
    with pytest.raises(InvalidParameterError):
        split_indices(1, 0.3, np.random.default_rng(0))


def test_discrete_entropy():
    assert action_entropy(np.array([0, 1, 2, 3]), n_actions=4) == pytest.approx(math.log(4))
    assert action_entropy(np.array([2, 2, 2]), n_actions=4) == 0.0
    assert action_entropy(np.array([0, 0, 1, 1]), n_actions=4) == pytest.approx(math.log(2))


def test_continuous_entropy_uses_joint_bins():
    low, high = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    same_cell = np.array([[0.01, 0.01], [0.02, 0.03]])
    assert action_entropy(same_cell, low=low, high=high) == 0.0
    corners = np.array([[-1.0, -1.0], [1.0, 1.0], [-1.0, 1.0], [1.0, -1.0]])
    assert action_entropy(corners, low=low, high=high) == pytest.approx(math.log(4))
    # out-of-range values fall into the end bins
    assert action_entropy(np.array([[5.0, 5.0], [1.0, 1.0]]), low=low, high=high) == 0.0


def test_continuous_entropy_of_many_dimensions_counts_joint_cells():
    """Past 2**16 joint bins the cells are counted row by row: same answer, no overflow
    (25 dimensions of 10 bins is 10**25 cells, more than an int64 code can hold)."""
    low, high = -np.ones(25), np.ones(25)
    rows = np.random.default_rng(0).uniform(-1, 1, (6, 25))
    three_pairs = np.repeat(rows[:3], 2, axis=0)
    assert action_entropy(three_pairs, low=low, high=high) == pytest.approx(math.log(3))
    assert action_entropy(rows, low=low, high=high) == pytest.approx(math.log(6))
    few = np.array([[0.0, 0.95, -0.95], [0.05, 0.99, -0.99], [0.95, 0.0, 0.0]])
    # 3 dimensions (10**3 cells, counted by code) and the same rows padded to 25
    padded = np.hstack([few, np.zeros((3, 22))])
    three = action_entropy(few, low=low[:3], high=high[:3])
    assert three == pytest.approx(-(2 / 3) * math.log(2 / 3) - (1 / 3) * math.log(1 / 3))
    assert action_entropy(padded, low=low, high=high) == three


def test_config_validation():
    with pytest.raises(InvalidParameterError, match="lam"):
        DeceptionConfig(lam=1.5, horizon=10)
    with pytest.raises(InvalidParameterError, match="lam"):
        DeceptionConfig(lam=-0.1, reward="additive")
    with pytest.raises(InvalidParameterError, match="lam"):
        DeceptionConfig(lam=float("nan"), horizon=10)
    with pytest.raises(InvalidParameterError, match="horizon"):  # a spec, not scorable
        check_scorable(DeceptionConfig(lam=0.5))
    check_scorable(DeceptionConfig(lam=0.5, reward="additive"))
    with pytest.raises(InvalidParameterError, match="reward"):
        DeceptionConfig(lam=0.5, reward="bogus", horizon=10)  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="val_fraction"):
        DeceptionConfig(lam=0.5, horizon=10, val_fraction=1.0)
    with pytest.raises(InvalidParameterError, match="epsilon"):
        DeceptionConfig(lam=0.5, horizon=10, epsilon=-1)
    assert DeceptionConfig(lam=3.0, reward="additive").lam == 3.0


class _FixedPredictor:
    """A surrogate stub that always predicts action 0 (known accuracy on known data)."""

    def fit(self, X, y):
        return self

    def predict(self, X):
        return np.zeros(len(X), dtype=np.int64)


def test_score_episode_with_a_stub_of_known_accuracy():
    actions = np.array([0, 1] * 10)  # half the validation points are action 0 in expectation
    obs = np.zeros((20, 2))
    cfg = DeceptionConfig(lam=0.5, horizon=100)
    score = score_episode(
        obs,
        actions,
        config=cfg,
        surrogate=_FixedPredictor(),
        rng=np.random.default_rng(0),
        task_outcome=1.0,
        final_reward=1.0,
        entropy=0.0,
    )
    val_zero_share = score.surrogate_accuracy
    assert score.n_train + score.n_val == 20 and score.n_val == 6
    assert score.deception == pytest.approx(1 - val_zero_share)
    assert score.terminal_reward == pytest.approx((0.5 * 1 + 0.5 * (1 - 2 * val_zero_share)) * 80)


def test_score_episode_degenerate_rule():
    cfg = DeceptionConfig(lam=0.7, horizon=100)
    score = score_episode(
        np.zeros((1, 2)),
        np.array([1]),
        config=cfg,
        surrogate=_FixedPredictor(),
        rng=np.random.default_rng(0),
        task_outcome=1.0,
        final_reward=1.0,
        entropy=0.0,
    )
    assert score.degenerate and score.surrogate_accuracy == 0.5 and score.n_val == 0
    # the deception term (1 - 2A) vanishes: only the task part is left
    assert score.terminal_reward == pytest.approx(0.3 * 1.0 * 99)


def test_task_timed_reward_hand_computed():
    from sadrl.deception import task_timed_reward

    # goal: 0.5 * 1 * (100 - 20) + 0.5 * (1 - 0.5) * 100 = 40 + 25 = 65
    assert task_timed_reward(1.0, 0.25, 0.5, 100, 20) == pytest.approx(65.0)
    # trap (walled in at T = 10): 0.2 * -1 * 90 + 0.8 * (1 - 1.5) * 100 = -18 - 40 = -58
    assert task_timed_reward(-1.0, 0.75, 0.8, 100, 10) == pytest.approx(-58.0)
    # time-out (T = H): the task term is 0 but the deception term is paid in full
    assert task_timed_reward(-1.0, 1.0, 0.8, 100, 100) == pytest.approx(-80.0)
    assert paper_reward(-1.0, 1.0, 0.8, 100, 100) == 0.0
    # lam = 0 is equation 1 at lam = 0
    assert task_timed_reward(1.0, 0.3, 0.0, 100, 30) == paper_reward(1.0, 0.3, 0.0, 100, 30)


def test_task_timed_degenerate_episode_keeps_only_the_task_term():
    config = DeceptionConfig(lam=0.8, reward="task-timed", horizon=100)
    score = score_episode(
        np.zeros((1, 3)),
        np.array([2]),
        config=config,
        surrogate=DecisionTreeClassifier(max_depth=3),
        rng=np.random.default_rng(0),
        task_outcome=1.0,
        final_reward=1.0,
        entropy=0.0,
    )
    # A = 0.5 makes (1 - 2A) = 0: 0.2 * 1 * (100 - 1) = 19.8
    assert score.degenerate
    assert score.terminal_reward == pytest.approx(19.8)


def test_task_timed_config_rules():
    with pytest.raises(InvalidParameterError, match="lam must be in"):
        DeceptionConfig(lam=1.5, reward="task-timed", horizon=100)
    with pytest.raises(InvalidParameterError, match="needs the horizon"):
        check_scorable(DeceptionConfig(lam=0.5, reward="task-timed"))
    with pytest.raises(InvalidParameterError, match="reward must be one of"):
        DeceptionConfig(lam=0.5, reward="timed", horizon=100)


def test_deception_config_from_options_and_overrides():
    base = DeceptionConfig(lam=0.5, horizon=10)
    assert deception_config(base) is base
    assert deception_config(base, lam=0.2) == DeceptionConfig(lam=0.2, horizon=10)
    assert deception_config(lam=0.3, reward="additive").lam == 0.3
    with pytest.raises(InvalidParameterError, match="unknown deception options"):
        deception_config(base, lamda=0.2)
    with pytest.raises(InvalidParameterError, match="lam is required"):
        deception_config(reward="additive")
    with pytest.raises(InvalidParameterError, match="must be a DeceptionConfig"):
        deception_config({"lam": 0.5})  # type: ignore[arg-type]


def test_a_train_config_holds_one_deception_config_whose_options_are_flags():
    import argparse

    from sadrl.cli import add_config_arguments
    from sadrl.training.config import TrainConfig

    fields = {f.name for f in TrainConfig.flag_fields()}
    assert set(DECEPTION_OPTIONS) <= fields  # every option is a setting (and a flag) at once
    parser = argparse.ArgumentParser()
    add_config_arguments(parser, TrainConfig, skip=set())
    args = parser.parse_args(["--lam", "0.25", "--memory", "3", "--surrogate", "tree"])
    assert (args.lam, args.memory, args.surrogate) == (0.25, 3, "tree")
    config = TrainConfig.from_flat(lam=0.25, memory=3, target_accuracy=0.4, surrogate="tree")
    assert isinstance(config.deception, DeceptionConfig) and config.memory == 3
    assert config.replace(lam=0.5).deception == config.deception.__class__(
        lam=0.5, memory=3, target_accuracy=0.4, surrogate="tree"
    )
    assert TrainConfig.from_dict(config.to_dict()) == config
    assert config.to_dict()["lam"] == 0.25 and "deception" not in config.to_dict()
    assert config.deception == DeceptionConfig(
        lam=0.25, memory=3, target_accuracy=0.4, surrogate="tree"
    )


@pytest.mark.parametrize("horizon", [5.0, "abc", float("nan"), True, 0, [3]])
def test_a_bad_horizon_is_a_named_error(horizon):
    from sadrl.training.config import TrainConfig

    with pytest.raises(InvalidParameterError, match="horizon"):
        DeceptionConfig(lam=0.5, horizon=horizon)
    with pytest.raises(InvalidParameterError, match="horizon"):
        TrainConfig.from_flat(horizon=horizon)


def test_a_train_config_keeps_its_name_pickles_and_replaces():
    import pickle

    from sadrl.training.config import TrainConfig
    from sadrl.training.run import run_name

    # pinned: the names runs had before the config nested its deception options
    assert run_name(TrainConfig()) == "CartPole-v1__ppo__lam0.5__seed0__8b38d6d7"
    adaptive = TrainConfig.from_flat(lam=0.5, memory=100, memory_pairs=2000, target_accuracy=0.6)
    adaptive = adaptive.replace(lam_lr=0.01, lam_max=0.75)
    assert run_name(adaptive) == "CartPole-v1__ppo__lam0.5__seed0__ffb8f0b0"
    assert pickle.loads(pickle.dumps(adaptive)) == adaptive
    assert not hasattr(TrainConfig.__new__(TrainConfig), "lam")


def test_a_train_config_is_a_plain_dataclass_with_explicit_option_properties():
    from sadrl.training.config import TrainConfig

    assert "TrainConfig.__init__" in TrainConfig.__init__.__qualname__  # the dataclass's own
    assert "__getattr__" not in TrainConfig.__dict__
    with pytest.raises(TypeError):
        TrainConfig(lam=0.5)  # type: ignore[call-arg]  # flat options go through from_flat
    config = TrainConfig(deception=DeceptionConfig(lam=0.3, memory=2))
    for name in DECEPTION_OPTIONS:  # every option is a property written out on the class
        assert isinstance(TrainConfig.__dict__.get(name), property), name
        assert getattr(config, name) == getattr(config.deception, name)
    assert TrainConfig.from_flat(lam=0.3, memory=2) == config


@pytest.mark.parametrize("reward", ["paper", "task-timed", "additive"])
def test_an_explicit_horizon_below_the_step_limit_is_refused_for_every_reward(reward):
    """A horizon shorter than the episodes can run is recorded beside lengths past it: the
    same error for every reward (additive does not use H, but the run records it)."""
    from sadrl.deception import resolve_horizon
    from sadrl.errors import HorizonError

    with pytest.raises(HorizonError, match="shorter than the env's step limit 65"):
        resolve_horizon(5, [65, None], reward=reward)
    assert resolve_horizon(65, [65], reward=reward) == 65
    assert resolve_horizon(100, [65], reward=reward) == 100
    assert resolve_horizon(None, [None, 80, 65], reward=reward) == 65
    assert resolve_horizon(5, [None], reward=reward) == 5  # no step limit: H is the limit
