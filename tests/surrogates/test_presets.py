"""Surrogate presets, space checks and the fresh-fit rules."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium import spaces
from sklearn.linear_model import LinearRegression, LogisticRegression
from sklearn.tree import DecisionTreeClassifier, DecisionTreeRegressor

from sadrl.errors import IncompatibleSpaceError, InvalidParameterError, UnknownNameError
from sadrl.surrogates.presets import PRESETS, default_surrogate, fit_predict, make_surrogate

DISCRETE = spaces.Discrete(4)
BOX2 = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)


def test_defaults_follow_the_action_space():
    assert default_surrogate(DISCRETE) == "tree"
    assert default_surrogate(BOX2) == "regression-tree"
    tree = make_surrogate(None, DISCRETE)
    assert isinstance(tree, DecisionTreeClassifier)
    assert tree.max_depth == 3 and tree.criterion == "entropy"
    reg = make_surrogate(None, BOX2)
    assert isinstance(reg, DecisionTreeRegressor) and reg.max_depth == 7


def test_every_shared_preset_builds_for_both_spaces():
    for name in ("random-forest", "knn", "linear", "mlp"):
        assert make_surrogate(name, DISCRETE) is not None
        assert make_surrogate(name, BOX2) is not None


def test_unknown_and_incompatible_names():
    with pytest.raises(UnknownNameError, match="presets"):
        make_surrogate("svm", DISCRETE)
    with pytest.raises(IncompatibleSpaceError):
        make_surrogate("tree", BOX2)
    with pytest.raises(IncompatibleSpaceError):
        make_surrogate("regression-tree", DISCRETE)
    with pytest.raises(IncompatibleSpaceError):
        make_surrogate(LinearRegression(), DISCRETE)
    with pytest.raises(IncompatibleSpaceError):
        make_surrogate(LogisticRegression(), BOX2)
    with pytest.raises(IncompatibleSpaceError):
        make_surrogate(None, spaces.MultiBinary(3))
    with pytest.raises(InvalidParameterError):
        make_surrogate(object(), DISCRETE)  # type: ignore[arg-type]


@pytest.mark.parametrize("name", list(PRESETS))
def test_every_preset_fits_tiny_and_multi_output_data(name):
    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, (7, 3))
    discrete = name != "regression-tree"
    if name != "regression-tree":
        y = np.array([0, 1, 2, 3, 0, 1, 2])
        pred = fit_predict(make_surrogate(name, DISCRETE), x[:3], y[:3], x[3:], seed=0)
        assert pred.shape == (4,)
    if name != "tree" or not discrete:
        y2 = rng.uniform(-1, 1, (7, 2))
        pred = fit_predict(make_surrogate(name, BOX2), x[:3], y2[:3], x[3:], seed=0)
        assert pred.shape == (4, 2)


def test_constant_training_actions_are_predicted_as_that_action():
    # logistic regression refuses a single class; the rule makes every preset defined here
    x = np.arange(10, dtype=float).reshape(5, 2)
    pred = fit_predict(LogisticRegression(), x[:3], np.array([2, 2, 2]), x[3:], seed=0)
    assert pred.tolist() == [2, 2]


def test_fits_are_seeded_and_from_a_fresh_copy():
    rng = np.random.default_rng(1)
    x, y = rng.uniform(-1, 1, (60, 3)), rng.integers(0, 4, 60)
    template = make_surrogate("random-forest", DISCRETE)
    a = fit_predict(template, x[:40], y[:40], x[40:], seed=3)
    b = fit_predict(template, x[:40], y[:40], x[40:], seed=3)
    assert np.array_equal(a, b)
    assert not hasattr(template, "estimators_")  # the template itself is never fitted


def test_non_sklearn_estimators_are_deep_copied():
    class Counting:
        def __init__(self):
            self.fits = 0

        def fit(self, X, y):
            self.fits += 1
            self.value = int(y[0])
            return self

        def predict(self, X):
            return np.full(len(X), self.value)

    template = Counting()
    y = np.array([1, 2, 1])
    pred = fit_predict(template, np.zeros((3, 1)), y, np.zeros((2, 1)), seed=0)
    assert pred.tolist() == [1, 1] and template.fits == 0


@pytest.mark.parametrize("name", ["tree", "regression-tree"])
def test_tree_fast_path_predicts_what_the_checked_path_predicts(name):
    from sklearn.base import clone

    from sadrl.surrogates.presets import fit_predict, make_surrogate

    discrete = name == "tree"
    space = spaces.Discrete(4) if discrete else spaces.Box(-1, 1, (2,))
    template = make_surrogate(name, space)
    rng = np.random.default_rng(3)
    for n in (5, 30, 170):
        x = rng.uniform(-1, 1, (n, 12))  # float64: the fast path converts like the checks do
        y = rng.integers(0, 4, n) if discrete else rng.uniform(-1, 1, (n, 2))
        k = int(0.7 * n)
        checked = clone(template).set_params(random_state=11).fit(x[:k], y[:k]).predict(x[k:])
        np.testing.assert_array_equal(fit_predict(template, x[:k], y[:k], x[k:], seed=11), checked)
    assert template.__dict__.get("tree_") is None  # the template itself is never fitted


def test_user_trees_are_validated_before_the_fast_path():
    with pytest.raises(InvalidParameterError, match="max_depth"):
        make_surrogate(DecisionTreeClassifier(max_depth=-1), spaces.Discrete(2))
    with pytest.raises(InvalidParameterError, match="criterion"):
        make_surrogate(DecisionTreeRegressor(criterion="bogus"), spaces.Box(-1, 1, (2,)))
