"""OnlineOpponent: a rolling memory, a refit schedule, and readiness."""

from __future__ import annotations

import numpy as np
import pytest

from sadrl.adversaries import OnlineOpponent, OpponentSpec
from sadrl.errors import InvalidParameterError


def _rng():
    return np.random.default_rng(0)


def test_not_ready_until_min_samples_then_refits_on_schedule():
    opp = OnlineOpponent(OpponentSpec(memory=50, refit_every=3, min_samples=10))
    assert not opp.ready
    with pytest.raises(InvalidParameterError, match="no model yet"):
        opp.predict(np.zeros((1, 2)))
    opp.observe(np.ones((6, 2)), np.ones(6, dtype=int))
    assert not opp.end_episodes(1, _rng())  # 6 < 10 pairs: still the static opponent
    opp.observe(np.ones((6, 2)), np.ones(6, dtype=int))
    assert opp.end_episodes(1, _rng()) and opp.ready and opp.fits == 1  # first fit at once
    assert not opp.end_episodes(2, _rng())  # 2 of 3 episodes since the fit
    assert opp.end_episodes(1, _rng()) and opp.fits == 2
    opp.forget()
    assert not opp.ready and opp.n_samples == 0


def test_memory_keeps_the_most_recent_pairs():
    opp = OnlineOpponent(OpponentSpec(memory=4, refit_every=1, min_samples=4))
    opp.observe(np.zeros((3, 1)), np.zeros(3, dtype=int))  # old behaviour: action 0
    opp.observe(np.ones((5, 1)), np.full(5, 2))  # new behaviour fills the memory: action 2
    assert opp.n_samples == 4
    opp.end_episodes(1, _rng())
    assert opp.predict(np.zeros((1, 1)))[0] == 2  # the old pairs are gone


def test_learns_a_state_dependent_rule_and_continuous_actions():
    x = np.random.default_rng(1).uniform(-1, 1, size=(400, 2))
    opp = OnlineOpponent(OpponentSpec(memory=1000, min_samples=100))
    opp.observe(x, (x[:, 0] > 0).astype(int))
    opp.end_episodes(1, _rng())
    assert list(opp.predict(np.array([[0.5, 0.0], [-0.5, 0.0]]))) == [1, 0]
    cont = OnlineOpponent(OpponentSpec(memory=1000, min_samples=100))
    cont.observe(x, np.stack([x[:, 0], -x[:, 1]], axis=1))
    cont.end_episodes(1, _rng())
    np.testing.assert_allclose(cont.predict(np.array([[0.5, 0.5]])), [[0.5, -0.5]], atol=0.2)


@pytest.mark.parametrize("model", ["tree-3", "tree-7", "tree-full"])
def test_a_tree_opponent_predicts_what_its_checked_predict_gives(model):
    """The tree opponents skip their input checks on the opponent's own float32 view:
    the same predictions as the checked call, for a feature subset, a non-contiguous
    batch, one row, and continuous actions; a non-finite row still goes through the
    checks (and is refused as before)."""
    rng = np.random.default_rng(3)
    x = rng.integers(0, 6, size=(600, 5)).astype(np.float64)
    for actions in (rng.integers(0, 4, 600), rng.uniform(-1, 1, (600, 2))):
        opp = OnlineOpponent(OpponentSpec(model=model, memory=1000, min_samples=100), (0, 2, 4))
        opp.observe(x, actions)
        opp.end_episodes(1, _rng())
        probes = rng.integers(-1, 7, size=(50, 5)).astype(np.float64)
        for batch in (probes, probes[::2], probes[:1]):
            view = opp._view(batch)
            assert np.array_equal(opp.predict(batch), opp._model.predict(view))
        with pytest.raises(ValueError, match="infinity"):
            opp.predict(np.full((1, 5), np.inf))


def test_knn_opponent_fits_on_fewer_pairs_than_neighbours():
    opp = OnlineOpponent(OpponentSpec(model="knn", memory=10, min_samples=3))
    opp.observe(np.arange(3.0).reshape(3, 1), np.array([0, 1, 1]))
    assert opp.end_episodes(1, _rng())
    assert opp.predict(np.array([[2.0]]))[0] == 1


def test_the_factory_hook_gives_a_fresh_opponent_where_the_env_learns_by_its_own_rule():
    from sadrl.adversaries import learns, with_opponent
    from sadrl.envs.sam_dynamics import SamParams

    agw, sam = "sadrl/AdversarialGridWorld-v0", "sadrl/SharksAndMinnows-v0"
    assert learns(agw, {"observer_rule": "surrogate"}) and not learns(agw, {})
    assert learns(sam, {"params": SamParams(shark_policy="rollout")})
    assert not learns(sam, {"shark_policy": "lead"}) and not learns("CartPole-v1", {})
    kwargs = {"observer_rule": "surrogate", "opponent": {"min_samples": 7}}
    first, second = with_opponent(agw, kwargs), with_opponent(agw, kwargs)
    assert first["opponent"] is not second["opponent"]  # every env its own opponent
    assert first["opponent"].spec.min_samples == 7 and kwargs["opponent"] == {"min_samples": 7}
    with pytest.raises(InvalidParameterError, match="no learning opponent"):
        with_opponent(agw, {"opponent": {"min_samples": 7}})
