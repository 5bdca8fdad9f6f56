"""Opponent-model families: the registry, its errors, and the sequence features."""

from __future__ import annotations

import numpy as np
import pytest

from sadrl.adversaries import FAMILIES, OpponentSpec, family, window_features
from sadrl.errors import InvalidParameterError, UnknownNameError


def test_the_suite_has_the_issues_families():
    assert list(FAMILIES) == [
        "tree-3",
        "tree-7",
        "tree-full",
        "forest",
        "knn",
        "boosting",
        "mlp",
        "sequence",
    ]
    assert family("sequence").window == 3
    assert family("tree-7").estimator(True, 0).max_depth == 7
    assert family("tree-full").estimator(False, 0).max_depth is None


def test_unknown_family_is_a_named_error():
    with pytest.raises(UnknownNameError, match="unknown adversary 'oracle'"):
        family("oracle")


def test_env_opponents_refuse_sequence_models_and_bad_sizes():
    with pytest.raises(InvalidParameterError, match="per-state"):
        OpponentSpec(model="sequence")
    with pytest.raises(InvalidParameterError, match="memory"):
        OpponentSpec(memory=0)
    with pytest.raises(InvalidParameterError, match="min_samples"):
        OpponentSpec(memory=10, min_samples=20)
    with pytest.raises(UnknownNameError):
        OpponentSpec(model="oracle")


def test_window_features_by_hand():
    # two episodes: steps 0, 1, 2 and then 0, 1; one feature; discrete actions of 3
    obs = np.array([[10.0], [11.0], [12.0], [20.0], [21.0]])
    actions = np.array([0, 2, 1, 1, 0])
    step = np.array([0, 1, 2, 0, 1])
    x = window_features(obs, actions, step, window=2, n_actions=3)
    # columns: obs_t, obs_t-1, obs_t-2, onehot(a_t-1), onehot(a_t-2), available
    expected = np.array(
        [
            [10, 0, 0, 0, 0, 0, 0, 0, 0, 0.0],
            [11, 10, 0, 1, 0, 0, 0, 0, 0, 0.5],
            [12, 11, 10, 0, 0, 1, 1, 0, 0, 1.0],
            [20, 0, 0, 0, 0, 0, 0, 0, 0, 0.0],  # a new episode sees nothing of the last
            [21, 20, 0, 0, 1, 0, 0, 0, 0, 0.5],
        ]
    )
    np.testing.assert_array_equal(x, expected)


def test_window_features_continuous_actions_and_shapes():
    obs = np.zeros((3, 2))
    actions = np.array([[0.1, 0.2], [0.3, 0.4], [0.5, 0.6]])
    x = window_features(obs, actions, np.arange(3), window=1)
    assert x.shape == (3, 2 + 2 + 2 + 1)
    np.testing.assert_allclose(x[2, 4:6], [0.3, 0.4])
    with pytest.raises(InvalidParameterError):
        window_features(obs, actions[:2], np.arange(3), window=1)
