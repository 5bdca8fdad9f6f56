"""The learned goal recogniser: fitted on 70 % of the episodes, scored on the rest."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from sadrl.adversaries import learned_recogniser as lr
from sadrl.adversaries.families import family, fit_single_threaded
from sadrl.adversaries.learned_recogniser import LEARNED, posteriors, prefix_features
from sadrl.baselines import DeceptivePlanner, play_references
from sadrl.deception import split_indices
from sadrl.errors import InvalidParameterError


@pytest.fixture(scope="module")
def greedy_episodes():
    env = gym.make("sadrl/DecoyGridWorld-v0", decoys=1)
    return play_references(DeceptivePlanner("honest_greedy"), env, range(60))


def test_posteriors_cover_the_held_out_episodes_and_sum_to_one(greedy_episodes):
    for name in LEARNED:
        posts = posteriors(greedy_episodes, name, seed=0)
        assert len(posts) == 18  # 30 % of 60
        for i, post in posts.items():
            assert post.shape == (greedy_episodes[i].steps + 1, 2)
            np.testing.assert_allclose(post.sum(axis=1), 1.0)


def test_it_learns_a_predictable_navigator_better_than_chance(greedy_episodes):
    posts = posteriors(greedy_episodes, "boosting", seed=0)
    late = [post[int(0.75 * (len(post) - 1)), greedy_episodes[i].real] for i, post in posts.items()]
    assert np.mean(late) > 0.6  # chance: 0.5


def test_inputs_and_bad_settings(greedy_episodes):
    ep = greedy_episodes[0]
    assert prefix_features(ep).shape == (ep.steps + 1, 5 + 4 * 2)
    with pytest.raises(InvalidParameterError):
        posteriors(greedy_episodes, "bogus")
    with pytest.raises(InvalidParameterError):
        posteriors(greedy_episodes[:3], "boosting")


def test_one_predict_over_the_held_out_episodes_equals_one_per_episode(greedy_episodes):
    """The posteriors are predicted in one call; the numbers are those of the call per
    held-out episode they replaced, float for float."""
    for name, (fam, window) in LEARNED.items():
        inputs = [lr._windowed(prefix_features(e), window) for e in greedy_episodes]
        train, test = split_indices(len(inputs), lr.TEST_FRACTION, np.random.default_rng(0))
        x = np.vstack([inputs[i] for i in train])
        y = np.concatenate([np.full(len(inputs[i]), greedy_episodes[i].real) for i in train])
        model = fit_single_threaded(family(fam).estimator(True, 0), x, y)
        posts = posteriors(greedy_episodes, name, seed=0)
        assert sorted(posts) == [int(i) for i in test]
        for i in test:
            np.testing.assert_array_equal(posts[int(i)], model.predict_proba(inputs[i]))
