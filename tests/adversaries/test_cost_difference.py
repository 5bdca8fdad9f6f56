"""The cost-difference recogniser over a per-episode candidate set, by hand."""

from __future__ import annotations

import numpy as np
import pytest

from sadrl.adversaries.cost_difference import DecoyEpisode, costs, distance_map, posterior
from sadrl.errors import InvalidParameterError


def _episode(cells, obstacles=None) -> DecoyEpisode:
    steps = len(cells) - 1
    return DecoyEpisode(
        cells=np.array(cells),
        candidates=np.array([(0, 4), (4, 0)]),
        real=1,
        new_obstacles=obstacles or [[] for _ in range(steps)],
        success=False,
        width=5,
        height=5,
    )


def test_a_hand_drawn_path_on_the_empty_grid():
    post = posterior(_episode([(0, 0), (1, 0), (2, 0)]))
    # k = 0: both costs 0; k = 1: (4, 0) costs 1 + 3 - 4 = 0, (0, 4) costs 1 + 5 - 4 = 2
    np.testing.assert_allclose(post[0], [0.5, 0.5])
    np.testing.assert_allclose(post[1], [np.exp(-2) / (1 + np.exp(-2)), 1 / (1 + np.exp(-2))])
    np.testing.assert_allclose(post[2], [np.exp(-4) / (1 + np.exp(-4)), 1 / (1 + np.exp(-4))])
    np.testing.assert_allclose(post.sum(axis=1), 1.0)


def test_distances_go_around_the_obstacles_seen_so_far():
    # an obstacle at (3, 0) placed on step 2: from (2, 0) the goal (4, 0) is 4 steps away
    ep = _episode([(0, 0), (1, 0), (2, 0)], obstacles=[[], [(3, 0)]])
    np.testing.assert_allclose(costs(ep)[2], [4.0, 2.0])  # (0, 4): 2 + 6 - 4; (4, 0): 2 + 4 - 4
    np.testing.assert_allclose(costs(ep, distance="manhattan")[2], [4.0, 0.0])
    walled = distance_map((4, 0), frozenset({(3, 0), (4, 1)}), 5, 5)
    assert np.isinf(walled[0, 0]) and walled[0, 4] == 0


def test_beta_zero_is_uniform_and_bad_settings_are_errors():
    post = posterior(_episode([(0, 0), (1, 0)]), beta=0.0)
    np.testing.assert_allclose(post, 0.5)
    with pytest.raises(InvalidParameterError):
        posterior(_episode([(0, 0)]), beta=-1.0)
    with pytest.raises(InvalidParameterError):
        posterior(_episode([(0, 0)]), distance="euclid")
