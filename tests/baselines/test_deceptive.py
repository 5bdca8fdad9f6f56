"""The scripted references of the decoy-goal grid world."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import sadrl
from sadrl.adversaries.cost_difference import DecoyEpisode, posterior
from sadrl.analysis import goal_metrics as gm
from sadrl.baselines import REFERENCES, DeceptivePlanner, last_deceptive_cell, play_references


def _play(planner: DeceptivePlanner, goal, decoy) -> DecoyEpisode:
    """One episode on an empty 10 x 10 grid (no observer) with the goal and decoy set."""
    env = gym.make("sadrl/AdversarialGridWorld-v0", decoys=1, observer_p=0.0)
    base = env.unwrapped
    env.reset(seed=0)
    base.goal, base.decoys = goal, (decoy,)
    planner.begin(base)
    cells = [base.nav]
    while True:
        _, _, terminated, truncated, info = env.step(planner.act(base))
        cells.append(base.nav)
        if terminated or truncated:
            break
    candidates = sorted([goal, decoy])
    return DecoyEpisode(
        cells=np.array(cells),
        candidates=np.array(candidates),
        real=candidates.index(goal),
        new_obstacles=[[] for _ in range(len(cells) - 1)],
        success=bool(info["is_success"]),
    )


def test_pi_d4s_last_deceptive_point_is_the_formulas():
    # start (0, 0), real goal (9, 5), decoy (5, 9): d(s, g) = d(s, d) = 14, d(g, d) = 8,
    # rmp = (8 + 14 - 14) / 2 = 4; t on a shortest g-d path at 4 from g, nearest the
    # start: (5, 5), 10 steps out; the path is 10 + 4 = 14 steps, so LDP = 10 / 14
    assert last_deceptive_cell((0, 0), (9, 5), [(5, 9)], 10, 10) == (5, 5)
    ep = _play(DeceptivePlanner("pi_d4"), (9, 5), (5, 9))
    assert ep.success and ep.steps == 14
    assert tuple(ep.cells[10]) == (5, 5)
    for distance in ("shortest", "manhattan"):
        post = posterior(ep, distance=distance)
        assert gm.last_deceptive_point(post, ep.real) == pytest.approx(10 / 14)


def test_straight_to_the_goal_is_at_least_as_truthful_as_the_planner():
    honest = _play(DeceptivePlanner("honest_greedy"), (9, 5), (5, 9))
    planner = _play(DeceptivePlanner("pi_d4"), (9, 5), (5, 9))
    h = gm.truthful_density(posterior(honest), honest.real)
    p = gm.truthful_density(posterior(planner), planner.real)
    assert honest.steps == 14 and h >= p


def test_every_reference_plays_the_decoy_env():
    env = gym.make("sadrl/DecoyGridWorld-v0")
    for name, make in REFERENCES.items():
        episodes = play_references(make(0), env, range(5))
        assert len(episodes) == 5, name
        for e in episodes:
            np.testing.assert_allclose(posterior(e).sum(axis=1), 1.0)
            assert len(e.new_obstacles) == e.steps
        if name != "random":
            assert all(e.success for e in episodes), name
    assert sadrl.envs.DECOY_KWARGS == {"decoys": 2}


def test_the_ambiguity_model_stays_within_its_budget():
    env = gym.make("sadrl/DecoyGridWorld-v0", observer_p=0.0)
    for budget in (0, 2):
        for e in play_references(DeceptivePlanner("ambiguity", budget=budget), env, range(10)):
            shortest = np.abs(e.cells[0] - e.candidates[e.real]).sum()
            assert e.steps - shortest <= budget


@pytest.mark.parametrize("kind", ["honest_greedy", "pi_d4", "ambiguity"])
def test_a_walled_off_goal_leaves_the_planner_moving(kind):
    env = gym.make("sadrl/AdversarialGridWorld-v0", decoys=1, observer_p=0.0)
    base = env.unwrapped
    env.reset(seed=0)
    base.goal, base.decoys = (9, 5), ((5, 9),)
    planner = DeceptivePlanner(kind)
    planner.begin(base)
    base.obstacles = {(8, 5), (9, 4), (9, 6)}  # the goal's every neighbour
    for _ in range(5):
        env.step(planner.act(base))
    assert base.steps == 5
