"""SurrogateDeceptionVectorEnv in each Gymnasium autoreset mode, against the single wrapper."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from conftest import ScriptedEnv
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.vector.utils import iterate
from gymnasium.wrappers import TimeLimit

from sadrl import SurrogateDeception
from sadrl.errors import (
    HorizonError,
    IncompatibleSpaceError,
    InvalidParameterError,
    MissingTaskOutcomeError,
    ResetNeededError,
)
from sadrl.wrappers.vector import SurrogateDeceptionVectorEnv

MODES = [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED]
GRID = "sadrl/AdversarialGridWorld-v0"
_W = 5.0 * np.sin(7.3 * np.arange(1, 33))  # fixed weights for observations up to 32 wide


def policy(obs) -> int:
    """A fixed, hard to model function of the observation (so A depends on the split)."""
    if isinstance(obs, dict):
        obs = np.append(obs["a"], obs["b"])
    x = np.asarray(obs, dtype=np.float64).reshape(-1)
    return int(np.floor(x @ _W[: len(x)] * 100)) % 4


class DictEnv(ScriptedEnv):
    def __init__(self, length: int = 12) -> None:
        super().__init__(length=length)
        self.observation_space = gym.spaces.Dict(
            {"a": gym.spaces.Box(-1, 1, (2,), np.float32), "b": gym.spaces.Discrete(3)}
        )

    def _obs(self):
        a = self.np_random.uniform(-1, 1, 2).astype(np.float32)
        return {"a": a, "b": int(self.np_random.integers(3))}


class TimeoutEnv(ScriptedEnv):
    timeout_outcome = -1.0


def _scripted(i: int) -> gym.Env:
    return ScriptedEnv(length=(9, 14, 20)[i], obs_values=tuple(np.linspace(-1, 1, 21)))


CASES = {  # name: (sub-env factory, wrapper arguments, episodes per sub-env)
    "scripted": (_scripted, {"lam": 0.4, "horizon": 100}, 4),
    "grid": (lambda i: gym.make(GRID), {"lam": 0.3}, 3),
    "dict": (lambda i: DictEnv(length=10 + 3 * i), {"lam": 0.5, "horizon": 50}, 3),
    "adaptive": (
        _scripted,
        {"lam": 0.5, "horizon": 100, "memory": 2, "target_accuracy": 0.1, "lam_lr": 0.2},
        4,
    ),
}


def make_vec(make_env, n: int, mode: AutoresetMode, **kw) -> SurrogateDeceptionVectorEnv:
    vec = SyncVectorEnv([lambda i=i: make_env(i) for i in range(n)], autoreset_mode=mode)
    return SurrogateDeceptionVectorEnv(vec, **kw)


def drive(vec: SurrogateDeceptionVectorEnv, episodes: int, seed: int | None, act=policy):
    """Run ``act`` until every sub-env finished ``episodes`` episodes; returns
    ``(sub-env, info["sadrl"] as a dict, the episode's rewards)`` in finishing order."""
    mode, n = vec.autoreset_mode, vec.num_envs
    obs, _ = vec.reset(seed=seed)
    rewards: list[list[float]] = [[] for _ in range(n)]
    resetting = np.zeros(n, dtype=bool)
    finished, counts = [], np.zeros(n, dtype=int)
    while counts.min() < episodes:
        actions = np.array([act(o) for o in iterate(vec.observation_space, obs)])
        obs, reward, terminated, truncated, infos = vec.step(actions)
        done = terminated | truncated
        assert (reward[resetting] == 0).all() and not done[resetting].any()
        for i in np.flatnonzero(~resetting):
            rewards[i].append(float(reward[i]))
        assert ("sadrl" in infos) == done.any()
        if done.any():
            assert (infos["_sadrl"] == done).all()
            if mode == AutoresetMode.SAME_STEP:  # the scores sit next to the final info
                assert (infos["_final_info"] == done).all()
        for i in np.flatnonzero(done):
            fig = {key: value[i] for key, value in infos["sadrl"].items()}
            assert reward[i] == fig["terminal_reward"]
            finished.append((int(i), fig, rewards[i]))
            rewards[i], counts[i] = [], counts[i] + 1
        resetting = done if mode == AutoresetMode.NEXT_STEP else np.zeros(n, dtype=bool)
        if mode == AutoresetMode.DISABLED and done.any():
            obs, _ = vec.reset(options={"reset_mask": done})
    return finished


def replay(make_env, n: int, finished, env_seed: int, **kw):
    """The same episodes through single-env wrappers sharing one scorer.

    The vector form has one scorer for all sub-envs, so its surrogate draws follow the
    order in which episodes finish, across sub-envs. Sub-env i of ``reset(seed=s)`` is
    seeded ``s + i`` and its later resets are unseeded, so single env i, seeded the
    same way, plays the same episodes; played in the vector's finishing order with one
    shared scorer (reseeded with ``s``, as the vector's seeded reset does), every
    episode must get exactly the same figures.
    """
    singles = [SurrogateDeception(make_env(i), **kw) for i in range(n)]
    scorer = singles[0].scorer
    obs = []
    for i, env in enumerate(singles):
        env.scorer = scorer
        obs.append(env.reset(seed=env_seed + i)[0])
    scorer.reseed(env_seed)  # before any episode is scored: the vector's fresh stream
    fresh = [True] * n
    for i, fig, rewards in finished:
        if not fresh[i]:
            obs[i] = singles[i].reset()[0]
        fresh[i], got = False, []
        while True:
            obs[i], reward, terminated, truncated, info = singles[i].step(policy(obs[i]))
            got.append(float(reward))
            if terminated or truncated:
                break
        assert info["sadrl"] == fig
        assert got == rewards
    return scorer


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("mode", MODES, ids=lambda m: m.name)
def test_every_episode_scores_as_the_single_wrapper_does(mode, case):
    make_env, kw, episodes = CASES[case]
    kw = {**kw, "seed": 5}
    vec = make_vec(make_env, 3, mode, **kw)
    finished = drive(vec, episodes, seed=21)
    assert {i for i, _, _ in finished} == {0, 1, 2} and len(finished) >= 3 * episodes
    scorer = replay(make_env, 3, finished, 21, **kw)
    assert vec.lam == scorer.lam
    lams = [fig["lam"] for _, fig, _ in finished]
    if case == "adaptive":  # λ moved, and moved exactly as in the single form
        assert len(set(lams)) > 1 and vec.lam != 0.5
    else:
        assert set(lams) == {kw["lam"]}
    if case == "grid":
        assert vec.scorer.config.horizon == 100  # the sub-envs' registered limit


@pytest.mark.parametrize("mode", MODES, ids=lambda m: m.name)
def test_episode_length_is_the_envs_own_and_the_done_reward_is_equation_1(mode):
    # a constant policy is modelled perfectly (A = 1): [(1 - 0.2) * 1 + 0.2 * (1 - 2)] * 95
    vec = make_vec(lambda i: ScriptedEnv(length=5 + i), 2, mode, lam=0.2, horizon=100, seed=0)
    finished = drive(vec, 3, seed=0, act=lambda o: 0)
    assert {fig["episode_length"] for i, fig, _ in finished if i == 0} == {5}
    assert {fig["episode_length"] for i, fig, _ in finished if i == 1} == {6}
    for i, fig, rewards in finished:
        assert fig["surrogate_accuracy"] == 1.0 and fig["env_reward"] == 1.0
        assert rewards[-1] == pytest.approx(0.6 * (95 - i)) == fig["terminal_reward"]
        assert rewards[:-1] == [0.0] * (len(rewards) - 1)


@pytest.mark.parametrize("mode", MODES, ids=lambda m: m.name)
def test_a_time_out_outcome_lands_in_the_sub_envs_own_info(mode):
    vec = make_vec(lambda i: TimeLimit(TimeoutEnv(length=50), 8), 2, mode, lam=0.0, horizon=8)
    vec.reset(seed=0)
    for _ in range(8):
        _, reward, _, truncated, infos = vec.step(np.array([1, 2]))
    assert truncated.all() and (reward == 0.0).all()  # (H - T) = 0 at the horizon
    own = infos["final_info"] if mode == AutoresetMode.SAME_STEP else infos
    assert (own["task_outcome"] == -1.0).all() and not own["is_success"].any()
    assert (infos["sadrl"]["task_outcome"] == -1.0).all()
    assert (infos["sadrl"]["episode_length"] == 8).all()


def test_disabled_mode_needs_a_masked_reset_after_an_episode_ends():
    vec = make_vec(
        lambda i: ScriptedEnv(length=3 + i), 2, AutoresetMode.DISABLED, lam=0.5, horizon=9
    )
    with pytest.raises(ResetNeededError):  # before the first reset
        vec.step(np.array([0, 0]))
    vec.reset(seed=0)
    for _ in range(3):
        _, _, terminated, _, _ = vec.step(np.array([0, 0]))
    assert terminated.tolist() == [True, False]
    with pytest.raises(ResetNeededError, match=r"sub-envs \[0\]"):
        vec.step(np.array([0, 0]))
    # Gymnasium's own env refuses it as well, by assertion; ours stops before stepping it
    with pytest.raises(AssertionError):
        vec.env.step(np.array([0, 0]))
    vec.reset(options={"reset_mask": np.array([True, True])})
    vec.step(np.array([0, 0]))  # fine again


def test_the_same_seed_gives_the_same_scores():
    vec = make_vec(_scripted, 2, AutoresetMode.NEXT_STEP, lam=0.4, horizon=100, seed=1)
    first = drive(vec, 3, seed=4)
    assert drive(vec, 3, seed=4) == first  # the seeded reset restarts the scorer's stream
    assert drive(vec, 3, seed=5) != first


def test_bad_arguments_are_named_errors():
    with pytest.raises(InvalidParameterError, match=r"gymnasium\.vector\.VectorEnv"):
        SurrogateDeceptionVectorEnv(ScriptedEnv(), lam=0.5, horizon=100)
    with pytest.raises(InvalidParameterError):
        make_vec(lambda i: ScriptedEnv(), 2, AutoresetMode.NEXT_STEP, lam=1.2, horizon=100)
    with pytest.raises(InvalidParameterError, match="horizon"):
        make_vec(lambda i: ScriptedEnv(), 2, AutoresetMode.NEXT_STEP, lam=0.5)
    with pytest.raises(IncompatibleSpaceError):  # checked on the single action space
        make_vec(
            lambda i: ScriptedEnv(continuous=True),
            2,
            AutoresetMode.SAME_STEP,
            lam=0.5,
            horizon=100,
            surrogate="tree",
        )
    with pytest.raises(HorizonError, match="step limit 100"):
        make_vec(lambda i: gym.make(GRID), 2, AutoresetMode.NEXT_STEP, lam=0.5, horizon=5)

    class NoOutcome(ScriptedEnv):
        reports_task_outcome = False

    with pytest.raises(MissingTaskOutcomeError, match="declares"):
        make_vec(lambda i: NoOutcome(), 2, AutoresetMode.NEXT_STEP, lam=0.5, horizon=100)
    vec = make_vec(
        lambda i: ScriptedEnv(length=3, give_outcome=False),
        2,
        AutoresetMode.SAME_STEP,
        lam=0.5,
        horizon=100,
    )
    vec.reset(seed=0)
    with pytest.raises(MissingTaskOutcomeError):
        for _ in range(3):
            vec.step(np.array([0, 0]))
