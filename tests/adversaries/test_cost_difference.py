"""The cost-difference recogniser over a per-episode candidate set, by hand."""

from __future__ import annotations

import numpy as np
import pytest

from sadrl.adversaries import cost_difference as cd
from sadrl.adversaries.cost_difference import (
    DecoyEpisode,
    costs,
    costs_of,
    distance_map,
    distance_maps,
    posterior,
    posteriors_of,
)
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


def _random_episode(rng: np.random.Generator, steps: int) -> DecoyEpisode:
    """A random walk on a 6x6 grid with obstacles dropped on some steps (walling
    candidates off at times), for comparing the batched costs with the per-episode ones."""
    cells = [(int(rng.integers(6)), int(rng.integers(6)))]
    for _ in range(steps):
        dx, dy = [(0, 1), (1, 0), (0, -1), (-1, 0)][int(rng.integers(4))]
        x, y = cells[-1]
        cells.append((min(max(x + dx, 0), 5), min(max(y + dy, 0), 5)))
    placed = [
        [(int(rng.integers(6)), int(rng.integers(6)))] if rng.random() < 0.3 else []
        for _ in range(steps)
    ]
    return DecoyEpisode(
        cells=np.array(cells),
        candidates=np.array([(0, 5), (5, 0), (5, 5)]),
        real=0,
        new_obstacles=placed,
        success=False,
        width=6,
        height=6,
    )


def test_the_batched_costs_and_posteriors_equal_the_per_episode_ones():
    rng = np.random.default_rng(3)
    episodes = [_random_episode(rng, int(rng.integers(0, 30))) for _ in range(40)]
    expected = [cd._costs(e, "shortest") for e in episodes]
    batched = costs_of(episodes)
    for want, got, e in zip(expected, batched, episodes, strict=True):
        np.testing.assert_array_equal(got, want)  # whole steps and inf: equal exactly
        assert costs(e) is got  # cached on the episode, as costs() caches
    assert any(np.isinf(c).any() for c in batched)  # some candidate walled off
    for e, post in zip(episodes, posteriors_of(episodes), strict=True):
        rows = np.array([cd._normalised(row, 1.0) for row in costs(e)])
        np.testing.assert_array_equal(post, rows)  # float for float
        np.testing.assert_array_equal(posterior(e), rows)
    manhattan = posteriors_of(episodes, distance="manhattan", beta=0.5)
    for e, post in zip(episodes, manhattan, strict=True):
        rows = np.array([cd._normalised(row, 0.5) for row in cd._costs(e, "manhattan")])
        np.testing.assert_array_equal(post, rows)


def test_the_sweep_finds_scipys_distances():
    rng = np.random.default_rng(0)
    for _ in range(50):
        width, height = (int(v) for v in rng.integers(2, 12, 2))
        free = rng.random((height, width)) > 0.4 * rng.random()
        goals = np.stack([rng.integers(0, width, 3), rng.integers(0, height, 3)], axis=1)
        blocked = {(x, y) for y in range(height) for x in range(width) if not free[y, x]}
        np.testing.assert_array_equal(
            cd._wavefront(free[None], goals[None])[0],
            distance_maps(goals, blocked, width, height),
        )


def test_batched_bad_settings_are_errors():
    with pytest.raises(InvalidParameterError):
        posteriors_of([_episode([(0, 0)])], beta=float("nan"))
    with pytest.raises(InvalidParameterError):
        costs_of([_episode([(0, 0)])], distance="euclid")
