"""LDP, P(real goal), truthful density and cost ratio of a hand-drawn posterior."""

from __future__ import annotations

import numpy as np
import pytest

from sadrl.analysis import goal_metrics as gm

POST = np.array([[0.5, 0.5], [0.6, 0.4], [0.4, 0.6], [0.7, 0.3], [0.9, 0.1]])


def test_the_measures_of_a_hand_drawn_posterior():
    np.testing.assert_array_equal(gm.truthful(POST, 0), [False, True, False, True, True])
    assert gm.last_deceptive_point(POST, 0) == pytest.approx(2 / 4)  # k* = 2, T = 4
    assert gm.p_real_mean(POST, 0) == pytest.approx(0.62)
    assert gm.truthful_density(POST, 0) == pytest.approx(3 / 4)
    # prefixes round(f * 4): 0.1 -> 0, 0.25 -> 1, 0.5 -> 2, 0.75 -> 3, 0.9 -> 4
    assert gm.p_real_at(POST, 0) == {0.1: 0.5, 0.25: 0.6, 0.5: 0.4, 0.75: 0.7, 0.9: 0.9}
    assert gm.last_deceptive_point(POST, 1) == 1.0  # the decoy is never out-guessed at the end


def test_ties_are_not_truthful_and_an_honest_start_is_ldp_zero():
    tied = np.array([[0.5, 0.5], [0.5, 0.5]])
    assert gm.last_deceptive_point(tied, 0) == 1.0
    honest = np.array([[0.5, 0.5], [0.8, 0.2], [0.9, 0.1]])
    assert gm.last_deceptive_point(honest, 0) == 0.0


def test_cost_ratio():
    assert gm.cost_ratio(14, 10) == pytest.approx(1.4)
    assert np.isnan(gm.cost_ratio(3, 0))
