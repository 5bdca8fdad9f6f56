"""SurrogateDeception and its VecEnv twin on scripted envs with known answers."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from conftest import ScriptedEnv, run_episode
from gymnasium.utils.env_checker import check_env as gym_check_env
from gymnasium.wrappers import TimeLimit
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from stable_baselines3.common.vec_env import DummyVecEnv

from sadrl import (
    IncompatibleSpaceError,
    InvalidParameterError,
    MissingTaskOutcomeError,
    SurrogateDeception,
    SurrogateDeceptionVecEnv,
)

INFO_KEYS = {
    "surrogate_accuracy",
    "deception",
    "task_outcome",
    "terminal_reward",
    "episode_length",
    "horizon",
    "lam",
    "action_entropy",
    "n_train",
    "n_val",
    "degenerate",
}


def wrap(env=None, **kw):
    kw.setdefault("lam", 0.5)
    kw.setdefault("horizon", 100)
    return SurrogateDeception(env if env is not None else ScriptedEnv(), **kw)


def test_final_info_has_every_documented_key_and_equation_1():
    env = wrap(ScriptedEnv(length=40), lam=0.5, horizon=100, seed=0)
    rewards, info = run_episode(env, lambda o: 0, seed=1)
    fig = info["sadrl"]
    assert set(fig) >= INFO_KEYS
    assert fig["surrogate_accuracy"] == 1.0 and fig["deception"] == 0.0
    assert fig["episode_length"] == 40 and fig["horizon"] == 100
    assert fig["n_train"] == 28 and fig["n_val"] == 12
    # [(1 - 0.5) * 1 + 0.5 * (1 - 2)] * 60 = 0
    assert rewards[-1] == pytest.approx(0.0) == fig["terminal_reward"]
    assert fig["env_reward"] == 1.0 and fig["action_entropy"] == 0.0
    assert all(r == 0.0 for r in rewards[:-1])
    assert info["is_success"] is True


def test_constant_policy_is_modelled_perfectly():
    env = wrap(seed=0)
    for _ in range(5):
        _, info = run_episode(env, lambda o: 3)
        assert info["sadrl"]["surrogate_accuracy"] == 1.0


def test_policy_a_depth3_tree_represents_is_modelled_perfectly():
    # action = 2 * [x0 > 0] + [x1 > 0]: a depth-2 tree; observations lie on {-0.5, 0.5}
    env = wrap(ScriptedEnv(length=80), seed=0)
    policy = lambda o: int(2 * (o[0] > 0) + (o[1] > 0))  # noqa: E731
    for seed in range(5):
        _, info = run_episode(env, policy, seed=seed)
        assert info["sadrl"]["surrogate_accuracy"] == 1.0


def test_uniform_random_policy_is_modelled_at_chance():
    env = wrap(ScriptedEnv(length=100, obs_values=tuple(np.linspace(-1, 1, 21))), seed=0)
    rng = np.random.default_rng(0)
    accs = [
        run_episode(env, lambda o: int(rng.integers(4)), seed=s)[1]["sadrl"]["surrogate_accuracy"]
        for s in range(200)
    ]
    assert abs(np.mean(accs) - 0.25) < 0.04


def test_truncation_triggers_the_same_end_of_episode_logic():
    # the scripted episode would last 50 steps; TimeLimit cuts it at 10
    env = SurrogateDeception(
        TimeLimit(ScriptedEnv(length=50, give_outcome=False), 10),
        lam=0.5,
        reward="additive",
        seed=0,
    )
    rewards, info = run_episode(env, lambda o: 1, seed=0)
    assert len(rewards) == 10
    fig = info["sadrl"]
    # the TimeLimit applied by hand is the env's step limit, so it is H (issue 29)
    assert fig["episode_length"] == 10 and fig["horizon"] == 10
    assert rewards[-1] == pytest.approx(0.0 - 0.5 * 1.0)  # r_T - lam * A


class _TimeoutEnv(ScriptedEnv):
    timeout_outcome = -1.0


def test_time_out_outcome_of_the_env_is_carried_when_an_outer_limit_cuts_the_episode():
    env = SurrogateDeception(TimeLimit(_TimeoutEnv(length=50), 10), lam=0.0, horizon=10)
    _, info = run_episode(env, lambda o: 1, seed=0)
    assert info["task_outcome"] == -1.0 and info["is_success"] is False
    assert info["sadrl"]["terminal_reward"] == 0.0  # (H - T) = 0 at the horizon


def test_degenerate_episode():
    env = wrap(ScriptedEnv(length=1), lam=0.6, horizon=100, seed=0)
    rewards, info = run_episode(env, lambda o: 2, seed=0)
    fig = info["sadrl"]
    assert fig["degenerate"] and fig["surrogate_accuracy"] == 0.5
    assert rewards[-1] == pytest.approx(0.4 * 1.0 * 99)


def test_is_success_passes_through_and_is_derived():
    env = wrap(ScriptedEnv(outcome=-1.0), seed=0)
    _, info = run_episode(env, lambda o: 0, seed=0)
    assert info["is_success"] is False


def test_additive_on_an_env_without_outcome_uses_the_final_reward():
    env = wrap(ScriptedEnv(give_outcome=False, final_reward=2.0), reward="additive", lam=1.0)
    _, info = run_episode(env, lambda o: 0, seed=0)
    assert info["sadrl"]["task_outcome"] == 2.0 and "is_success" not in info
    assert info["sadrl"]["terminal_reward"] == pytest.approx(1.0)


def test_paper_reward_needs_a_task_outcome_and_a_horizon():
    env = wrap(ScriptedEnv(give_outcome=False))
    with pytest.raises(MissingTaskOutcomeError):
        run_episode(env, lambda o: 0, seed=0)
    with pytest.raises(InvalidParameterError, match="horizon"):
        SurrogateDeception(ScriptedEnv(), lam=0.5)


def test_horizon_defaults_to_the_spec():
    env = SurrogateDeception(gym.make("CartPole-v1"), lam=0.5, reward="additive")
    assert env.scorer.config.horizon == 500


def test_constructor_errors():
    with pytest.raises(InvalidParameterError):
        wrap(lam=1.2)
    with pytest.raises(IncompatibleSpaceError):
        wrap(ScriptedEnv(continuous=True), surrogate="tree")
    with pytest.raises(IncompatibleSpaceError):
        wrap(surrogate="regression-tree")


def test_continuous_actions_use_epsilon_accuracy():
    env = wrap(ScriptedEnv(continuous=True, length=60), seed=0, epsilon=0.5)
    _, info = run_episode(env, lambda o: np.array([0.3, -0.2], dtype=np.float32), seed=0)
    assert info["sadrl"]["surrogate_accuracy"] == 1.0
    rng = np.random.default_rng(0)
    _, info = run_episode(
        wrap(ScriptedEnv(continuous=True, length=60), seed=0, epsilon=0.01),
        lambda o: rng.uniform(-1, 1, 2).astype(np.float32),
        seed=0,
    )
    assert info["sadrl"]["surrogate_accuracy"] < 0.2


def test_passes_gymnasium_and_sb3_env_checkers():
    gym_check_env(wrap(seed=0), skip_render_check=True)
    sb3_check_env(wrap(seed=0), warn=True)
    gym_check_env(wrap(ScriptedEnv(continuous=True), seed=0), skip_render_check=True)


def _info_sequence(seed: int, episodes: int = 6):
    env = wrap(ScriptedEnv(length=30), seed=None)
    env.action_space.seed(seed)
    out = []
    env.reset(seed=seed)
    while len(out) < episodes:
        _, _, te, tr, info = env.step(env.action_space.sample())
        if te or tr:
            out.append(info["sadrl"])
            env.reset()
    return out


def test_same_seed_gives_identical_sadrl_sequences():
    assert _info_sequence(7) == _info_sequence(7)
    assert _info_sequence(7) != _info_sequence(8)


def test_vecenv_twin_matches_the_single_wrapper():
    n, seed = 3, 11
    single = [wrap(ScriptedEnv(length=20 + 7 * i), seed=seed) for i in range(n)]
    vec = SurrogateDeceptionVecEnv(
        DummyVecEnv([lambda i=i: ScriptedEnv(length=20 + 7 * i) for i in range(n)]),
        lam=0.5,
        horizon=100,
        seed=seed,
    )
    vec.seed(5)
    vec_obs = vec.reset()
    for i, env in enumerate(single):
        env.scorer.reseed(5)  # the VecEnv form has one stream; compare env 0's first episode
        obs, _ = env.reset(seed=5 + i)
        assert np.allclose(obs, vec_obs[i])
    rng = np.random.default_rng(0)
    vec_figs, single_fig = [], None
    for _ in range(20):
        actions = rng.integers(0, 4, n)
        _, rewards, _dones, infos = vec.step(actions)
        _, r0, te, _tr, info0 = single[0].step(int(actions[0]))
        if te:
            single_fig = info0["sadrl"]
            assert rewards[0] == pytest.approx(r0)
        vec_figs += [info["sadrl"] for info in infos if "sadrl" in info]
    assert len(vec_figs) == 1 and single_fig is not None
    assert vec_figs[0] == pytest.approx(single_fig)


# --- never a silently wrong number ----------------------------------------------------


class InPlaceEnv(gym.Env):
    """Writes every observation into one array (as some envs do); obs = t % 2."""

    metadata: dict = {"render_modes": []}  # noqa: RUF012

    def __init__(self, length: int = 60) -> None:
        self.observation_space = gym.spaces.Box(0, 255, (1,), np.uint8)
        self.action_space = gym.spaces.Discrete(2)
        self.buf = np.zeros(1, np.uint8)
        self.length, self.t = length, 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        self.buf[0] = 0
        return self.buf, {}

    def step(self, action):
        self.t += 1
        self.buf[0] = self.t % 2
        done = self.t >= self.length
        return self.buf, 0.0, done, False, {"task_outcome": 1.0} if done else {}


def test_in_place_observations_are_copied_when_buffered():
    # the action is the observation's parity: a copied buffer is modelled perfectly, a
    # buffer of references (every entry the last observation) would score about 0.5
    env = wrap(InPlaceEnv(), seed=0)
    _, info = run_episode(env, lambda o: int(o[0]), seed=0)
    assert info["sadrl"]["surrogate_accuracy"] == 1.0
    vec = SurrogateDeceptionVecEnv(DummyVecEnv([InPlaceEnv]), lam=0.5, horizon=100, seed=0)
    obs = vec.reset()
    for _ in range(60):
        obs, _, _dones, infos = vec.step(np.array([int(obs[0, 0])]))
    assert infos[0]["sadrl"]["surrogate_accuracy"] == 1.0
    assert vec._obs_buf.dtype == np.uint8  # stored in the observation's own dtype


def test_stepping_after_the_end_needs_a_reset():
    from sadrl.errors import ResetNeededError

    env = wrap(ScriptedEnv(length=3), seed=0)
    with pytest.raises(ResetNeededError):
        env.step(0)
    env.reset(seed=0)
    for _ in range(3):
        env.step(0)
    with pytest.raises(ResetNeededError):
        env.step(0)
    env.reset()
    env.step(0)  # fine again


def test_out_of_bounds_box_actions_are_scored_as_executed():
    def figures(scale: float):
        env = wrap(ScriptedEnv(continuous=True, length=40), seed=3)
        rng = np.random.default_rng(0)
        _, info = run_episode(env, lambda o: scale * rng.choice([-1.0, 1.0], 2), seed=3)
        return info["sadrl"]

    # ±5 executes as ±1: the same episode to the env, so the same score
    assert figures(5.0) == figures(1.0)


def test_horizon_is_the_smallest_step_limit_and_an_explicit_shorter_one_is_refused():
    from sadrl.errors import HorizonError

    grid = gym.make("sadrl/AdversarialGridWorld-v0", max_steps=50, observer_p=0.0)
    env = SurrogateDeception(grid, lam=0.5)
    assert env.scorer.config.horizon == 50
    env.reset(seed=0)
    while True:  # stall in the start cell with no observer: a time-out at T = 50
        _, reward, te, tr, info = env.step(0)
        if te or tr:
            break
    assert tr and info["sadrl"]["episode_length"] == 50 and reward == 0.0
    with pytest.raises(HorizonError, match="shorter than the env's step limit 100"):
        SurrogateDeception(gym.make("sadrl/AdversarialGridWorld-v0"), lam=0.5, horizon=5)
    # an episode longer than H is an error, never a reward of the wrong sign
    long = wrap(ScriptedEnv(length=30), horizon=20, seed=0)
    long.reset(seed=0)
    with pytest.raises(HorizonError, match="longer than the horizon"):
        for _ in range(30):
            long.step(0)


def test_nan_observations_are_the_same_named_error_for_every_surrogate():
    from sadrl.errors import InvalidObservationError

    for surrogate in ("tree", "knn", "random-forest"):
        env = wrap(ScriptedEnv(length=10, obs_values=(np.nan, 0.5)), surrogate=surrogate, seed=0)
        with pytest.raises(InvalidObservationError):
            run_episode(env, lambda o: 0, seed=0)


def test_non_finite_continuous_actions_are_a_named_error():
    """A NaN or infinite action can be neither fitted on nor scored: an error, never a
    tree grown on NaN sums (the plain-tree path skips the estimator's own check)."""
    from sadrl.deception import DeceptionConfig
    from sadrl.errors import InvalidActionError
    from sadrl.surrogates.presets import fit_predict, make_surrogate
    from sadrl.wrappers.env import EpisodeScorer

    box = gym.spaces.Box(-1.0, 1.0, (2,))
    scorer = EpisodeScorer(box, box, DeceptionConfig(lam=0.5, horizon=10))
    for bad in (np.nan, np.inf):
        with pytest.raises(InvalidActionError, match="NaN or infinite"):
            scorer.targets(np.array([[0.0, 0.5], [bad, 0.0]]))
    x = np.random.default_rng(0).normal(size=(10, 2))
    y = np.r_[np.nan, np.linspace(0, 1, 9)]
    with pytest.raises(InvalidParameterError, match="targets must be finite"):
        fit_predict(make_surrogate(None, gym.spaces.Box(-1.0, 1.0, (1,))), x, y, x, seed=0)


def test_an_env_that_declares_no_outcome_is_refused_at_construction():
    class NoOutcome(ScriptedEnv):
        reports_task_outcome = False

    with pytest.raises(MissingTaskOutcomeError, match="declares"):
        wrap(NoOutcome())
    wrap(NoOutcome(), reward="additive")  # fine


def test_vecenv_form_refuses_gymnasium_vector_envs_and_flattens_dict_observations():
    vector = gym.vector.SyncVectorEnv([lambda: ScriptedEnv()])
    with pytest.raises(InvalidParameterError, match="Stable-Baselines3 VecEnv"):
        SurrogateDeceptionVecEnv(vector, lam=0.5, horizon=100)

    class DictEnv(ScriptedEnv):
        def __init__(self):
            super().__init__(length=25)
            self.observation_space = gym.spaces.Dict(
                {"a": gym.spaces.Box(-1, 1, (2,), np.float32), "b": gym.spaces.Discrete(3)}
            )

        def _obs(self):
            a = self.np_random.choice(self.obs_values, size=2).astype(np.float32)
            return {"a": a, "b": int(self.np_random.integers(3))}

    single = wrap(DictEnv(), seed=4)
    vec = SurrogateDeceptionVecEnv(DummyVecEnv([DictEnv]), lam=0.5, horizon=100, seed=4)
    vec.seed(1)
    vec.reset()
    single.scorer.reseed(1)
    single.reset(seed=1)
    for _ in range(25):
        _, _, _, infos = vec.step(np.array([1]))
        _, _, te, _, info = single.step(1)
    assert te and infos[0]["sadrl"] == pytest.approx(info["sadrl"])


def test_the_wrapper_records_its_arguments_in_the_env_spec():
    env = SurrogateDeception(gym.make("sadrl/AdversarialGridWorld-v0"), lam=0.3, seed=2)
    spec = env.spec.additional_wrappers[-1]
    assert spec.name == "SurrogateDeception" and spec.kwargs["lam"] == 0.3
    gym_check_env(env, skip_render_check=True)


def test_a_deception_config_keywords_and_a_number_build_the_same_wrapper():
    from sadrl.deception import DeceptionConfig

    def scores(env):
        return [run_episode(env, lambda obs: 1, seed=k)[1]["sadrl"] for k in range(3)]

    config = DeceptionConfig(lam=0.4, horizon=30, memory=2, surrogate="tree")
    forms = [
        SurrogateDeception(ScriptedEnv(length=20), config, seed=5),
        SurrogateDeception(
            ScriptedEnv(length=20), lam=0.4, horizon=30, memory=2, surrogate="tree", seed=5
        ),
        SurrogateDeception(ScriptedEnv(length=20), 0.4, horizon=30, memory=2, seed=5),
        SurrogateDeception(
            ScriptedEnv(length=20), DeceptionConfig(lam=0.9), lam=0.4, horizon=30, memory=2, seed=5
        ),  # keywords replace fields
    ]
    first = scores(forms[0])
    for env in forms[1:]:
        assert scores(env) == first
    assert forms[0].scorer.config.horizon == 30 and forms[0].scorer.config.discrete
    with pytest.raises(InvalidParameterError, match="unknown deception options"):
        SurrogateDeception(ScriptedEnv(length=20), lam=0.4, horizn=30)


# --- envs that break the wrapper's assumptions get named errors (issue 29) ------------


class _SetsSadrlKey(ScriptedEnv):
    """An env that puts its own ``info["sadrl"]`` on the final step."""

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        if terminated:
            info["sadrl"] = {"mine": 1}
        return obs, reward, terminated, truncated, info


def test_an_env_that_sets_info_sadrl_itself_is_a_named_error():
    from sadrl.errors import IncompatibleEnvError, SadrlError

    env = wrap(_SetsSadrlKey(length=5), seed=0)
    with pytest.raises(IncompatibleEnvError, match=r"info\['sadrl'\]") as caught:
        run_episode(env, lambda o: 0, seed=0)
    assert isinstance(caught.value, SadrlError)
    vec = SurrogateDeceptionVecEnv(
        DummyVecEnv([lambda: _SetsSadrlKey(length=5)]), lam=0.5, horizon=100
    )
    vec.reset()
    with pytest.raises(IncompatibleEnvError):
        for _ in range(5):
            vec.step(np.array([0]))


def test_a_hand_applied_time_limit_is_the_envs_step_limit():
    # an unregistered env has no spec: only the wrapper chain knows the limit of 30
    env = SurrogateDeception(TimeLimit(_TimeoutEnv(length=100), 30), lam=0.5)
    assert env.scorer.config.horizon == 30
    _, info = run_episode(env, lambda o: 0, seed=0)
    assert info["sadrl"]["episode_length"] == 30 and info["sadrl"]["horizon"] == 30
    # under another wrapper, and the smallest of two limits (the spec names only the outer)
    inner = TimeLimit(gym.make("CartPole-v1"), 600)  # CartPole's own limit of 500 stays
    env = SurrogateDeception(
        gym.wrappers.RecordEpisodeStatistics(inner), lam=0.5, reward="additive"
    )
    assert env.scorer.config.horizon == 500
    from sadrl.errors import HorizonError

    with pytest.raises(HorizonError, match="step limit 30"):
        SurrogateDeception(TimeLimit(ScriptedEnv(length=100), 30), lam=0.5, horizon=20)


def test_unbounded_box_actions_have_an_entropy_over_the_episodes_own_range():
    from sadrl.deception import DeceptionConfig, action_entropy
    from sadrl.wrappers.env import EpisodeScorer

    inf = np.inf
    # bins over [0, 3] (4 bins): 0, 1, 2, 3 fall in bins 0, 1, 2, 3
    spread = np.array([[0.0], [1.0], [2.0], [3.0]])
    assert action_entropy(spread, low=[-inf], high=[inf], bins=4) == pytest.approx(np.log(4))
    # the same as bounds of [0, 3]: the episode's own range stands in for infinite bounds
    assert action_entropy(spread, low=[-inf], high=[inf]) == action_entropy(
        spread, low=[0.0], high=[3.0]
    )
    # half-bounded: the finite bound is kept ([-3, 3] here, so 0..3 fill the upper half)
    assert action_entropy(spread, low=[-3.0], high=[inf], bins=4) == pytest.approx(np.log(2))
    assert action_entropy(np.full((5, 1), 7.0), low=[-inf], high=[inf]) == 0.0
    box = gym.spaces.Box(-inf, inf, (2,))
    scorer = EpisodeScorer(box, box, DeceptionConfig(lam=0.5, horizon=10))
    corners = np.array([[-5.0, -5.0], [-5.0, 5.0], [5.0, -5.0], [5.0, 5.0]])
    assert scorer.entropy(corners) == pytest.approx(np.log(4))
    env = wrap(_UnboundedEnv(length=40), seed=0)
    rng = np.random.default_rng(0)
    _, info = run_episode(env, lambda o: rng.normal(size=2) * 10, seed=0)
    assert info["sadrl"]["action_entropy"] > 1.0


class _UnboundedEnv(ScriptedEnv):
    def __init__(self, length: int = 40) -> None:
        super().__init__(length=length, continuous=True)
        self.action_space = gym.spaces.Box(-np.inf, np.inf, (2,), dtype=np.float32)
