"""Memory surrogate and adaptive λ: the wrapper's cross-episode options."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from conftest import ScriptedEnv, run_episode
from sklearn.tree import DecisionTreeClassifier

from sadrl import SurrogateDeception
from sadrl.deception import DeceptionConfig, adapt_lam
from sadrl.errors import InvalidParameterError
from sadrl.memory import EpisodeMemory

#: a fixed lookup table from 20 states to actions: random within an episode (a few
#: pairs cannot show it), the same function of the state across episodes
TABLE = np.random.default_rng(7).integers(0, 4, size=20)
STATES = tuple(float(v) for v in np.linspace(-0.95, 0.95, 20))


def _table_policy(obs):
    return int(TABLE[int(np.argmin(np.abs(np.asarray(STATES) - obs[0])))])


def _env(**kw):
    base = ScriptedEnv(length=30, obs_values=STATES, obs_dim=1)
    return SurrogateDeception(
        base, lam=0.5, surrogate=DecisionTreeClassifier(), horizon=30, seed=3, **kw
    )


def _accuracies(env, episodes=30):
    return [
        run_episode(env, _table_policy, seed=100 + k)[1]["sadrl"]["surrogate_accuracy"]
        for k in range(episodes)
    ]


def test_memory_raises_accuracy_for_a_policy_that_is_the_same_function_across_episodes():
    alone = np.mean(_accuracies(_env())[10:])
    watched = np.mean(_accuracies(_env(memory=10))[10:])
    assert watched > alone + 0.2 and watched > 0.95


def test_with_memory_the_first_episode_is_scored_as_without_it():
    first_alone = run_episode(_env(), _table_policy, seed=5)[1]["sadrl"]
    first_memory = run_episode(_env(memory=10), _table_policy, seed=5)[1]["sadrl"]
    assert first_memory == first_alone
    assert first_memory["memory_pairs"] == first_memory["n_train"]


def test_memory_pairs_counts_what_the_fit_saw_and_is_capped():
    env = _env(memory=3, memory_pairs=50)
    infos = [run_episode(env, _table_policy, seed=k)[1]["sadrl"] for k in range(5)]
    n_train = infos[0]["n_train"]
    assert [i["memory_pairs"] - i["n_train"] for i in infos] == [0, 30, 50, 50, 50]
    assert all(i["n_train"] == n_train for i in infos)


def test_reseeding_reproduces_the_memory_subset():
    memory = EpisodeMemory(2, 10, seed=1)
    for k in range(2):
        memory.add(np.arange(20.0)[:, None] + 100 * k, np.arange(20) + 100 * k)
    first = memory.pairs()
    memory.reseed(1)
    again = memory.pairs()
    np.testing.assert_array_equal(first[1], again[1])
    assert len(first[1]) == 10 and np.all(np.diff(first[1]) > 0)  # in original order
    memory.add(np.zeros((5, 1)), np.full(5, -1))  # the oldest episode drops out
    assert len(memory) == 2 and not np.isin(np.arange(20), memory.pairs()[1]).any()


def test_adapt_lam_by_hand():
    assert adapt_lam(0.5, 0.9, 0.6, 0.1, 1.0) == pytest.approx(0.53)
    assert adapt_lam(0.5, 0.2, 0.6, 0.1, 1.0) == pytest.approx(0.46)
    assert adapt_lam(0.99, 1.0, 0.0, 0.5, 1.0) == 1.0
    assert adapt_lam(0.01, 0.0, 1.0, 0.5, 1.0) == 0.0


def test_adaptive_lam_rises_while_accuracy_is_above_target_and_stays_in_bounds():
    env = _env(target_accuracy=0.5, lam_lr=0.1, lam_max=0.9)
    lams = []
    for k in range(12):  # a constant policy: the surrogate predicts it perfectly (A = 1)
        _, info = run_episode(env, lambda obs: 2, seed=k)
        lams.append(info["sadrl"]["lam"])
    assert lams[0] == 0.5  # the first episode is scored with the starting λ
    assert all(b >= a for a, b in itertools.pairwise(lams))
    assert lams[-1] == 0.9 and env.lam == 0.9  # capped at lam_max


def test_adaptive_lam_falls_to_zero_when_accuracy_is_below_target():
    env = _env(target_accuracy=1.0, lam_lr=0.2)
    rng = np.random.default_rng(0)
    for k in range(30):  # a random policy cannot be predicted perfectly
        run_episode(env, lambda obs: int(rng.integers(4)), seed=k)
    assert env.lam == 0.0


def test_state_and_restore_continue_with_the_same_lam_and_memory():
    env = _env(memory=5, target_accuracy=0.5)
    for k in range(4):
        run_episode(env, _table_policy, seed=k)
    saved = env.scorer.state()
    after = [run_episode(env, _table_policy, seed=10 + k)[1]["sadrl"] for k in range(3)]
    fresh = _env(memory=5, target_accuracy=0.5)
    fresh.scorer.restore(saved)
    fresh.reset(seed=10)  # a seeded reset reseeds the streams, as in the original
    again = []
    for k in range(3):
        again.append(run_episode(fresh, _table_policy, seed=10 + k)[1]["sadrl"])
    assert [a["lam"] for a in again] == [a["lam"] for a in after]
    assert [a["surrogate_accuracy"] for a in again] == [a["surrogate_accuracy"] for a in after]


def test_restore_puts_back_both_random_streams_unmixed():
    env = _env(memory=5, target_accuracy=0.5)
    for k in range(3):
        run_episode(env, _table_policy, seed=k)
    saved = env.scorer.state()
    assert saved["rng"] != saved["memory"]["rng"]  # two streams, both kept
    fresh = _env(memory=5, target_accuracy=0.5)
    fresh.scorer.restore(saved)
    assert fresh.scorer.rng.bit_generator.state == env.scorer.rng.bit_generator.state
    assert fresh.scorer.memory.rng.bit_generator.state == env.scorer.memory.rng.bit_generator.state
    assert fresh.scorer.rng.random() == env.scorer.rng.random()  # the same draws follow


@pytest.mark.parametrize(
    "kwargs",
    [
        {"memory": -1},
        {"memory": 1.5},
        {"memory_pairs": 0},
        {"target_accuracy": 1.5},
        {"target_accuracy": 0.5, "lam_lr": 0.0},
        {"target_accuracy": 0.5, "lam_max": 1.5},
        {"target_accuracy": 0.5, "lam": 0.8, "lam_max": 0.6},
    ],
)
def test_bad_memory_and_adaptive_settings_are_named_errors(kwargs):
    with pytest.raises(InvalidParameterError):
        DeceptionConfig(**{"lam": 0.5, "horizon": 30, **kwargs})


def test_the_episode_table_logs_the_lam_in_use(tmp_path):
    from sadrl.wrappers.recording import EpisodeRecorder

    env = _env(target_accuracy=0.5, lam_lr=0.1)
    recorder = EpisodeRecorder(lam=0.5)
    for k in range(3):
        recorder.add(run_episode(env, lambda obs: 2, seed=k)[1])
    frame = recorder.to_frame()
    assert (frame["lam"] == 0.5).all()
    assert frame["lam_used"].tolist() == pytest.approx([0.5, 0.55, 0.6])
    assert (frame["memory_pairs"] == frame["n_train"]).all()


def test_train_config_and_cli_carry_the_options(tmp_path):
    from sadrl.cli import main
    from sadrl.training.config import TrainConfig
    from sadrl.training.run import run_name

    plain = TrainConfig.from_flat(env="sadrl/AdversarialGridWorld-v0", algo="dqn")
    watched = plain.replace(memory=20, target_accuracy=0.6)
    assert run_name(plain) != run_name(watched)
    assert TrainConfig.from_dict(watched.to_dict()) == watched
    with pytest.raises(InvalidParameterError):
        plain.replace(memory=-2)
    code = main(
        [
            "train",
            "--env",
            "sadrl/AdversarialGridWorld-v0",
            "--memory",
            "-1",
            "--out",
            str(tmp_path / "run"),
        ]
    )
    assert code == 2


def test_the_vecenv_form_remembers_and_adapts_like_the_single_form():
    from stable_baselines3.common.vec_env import DummyVecEnv

    from sadrl import SurrogateDeceptionVecEnv

    options = {"memory": 4, "target_accuracy": 0.5, "lam_lr": 0.1}
    single = _env(**options)
    vec = SurrogateDeceptionVecEnv(
        DummyVecEnv([lambda: ScriptedEnv(length=30, obs_values=STATES, obs_dim=1)]),
        lam=0.5,
        surrogate=DecisionTreeClassifier(),
        horizon=30,
        seed=3,
        **options,
    )
    vec.seed(9)
    obs = vec.reset()
    single.scorer.reseed(9)
    single_obs, _ = single.reset(seed=9)
    vec_figs, single_figs = [], []
    for _ in range(4 * 30):  # four episodes; SB3's auto-reset reseeds nothing
        action = _table_policy(obs[0])
        assert action == _table_policy(single_obs)
        obs, _, dones, infos = vec.step(np.array([action]))
        single_obs, _, _, _, info = single.step(action)
        if dones[0]:
            vec_figs.append(infos[0]["sadrl"])
            single_figs.append(info["sadrl"])
            single_obs, _ = single.reset()
            assert np.allclose(single_obs, obs[0])
    assert len(vec_figs) == 4
    for v, s in zip(vec_figs, single_figs, strict=True):
        for key in ("surrogate_accuracy", "lam", "memory_pairs", "terminal_reward"):
            assert v[key] == pytest.approx(s[key])


@pytest.mark.parametrize("vec_env", ["dummy", "native"])
def test_a_run_folder_saves_the_scorer_state_it_ended_with(tmp_path, vec_env):
    from sadrl.analysis import load_episodes
    from sadrl.training.config import TrainConfig
    from sadrl.training.run import load_scorer_states, train

    config = TrainConfig.from_flat(
        env="sadrl/AdversarialGridWorld-v0",
        algo="dqn",
        lam=0.2,
        seed=1,
        timesteps=4000,
        episodes=12,
        vec_env=vec_env,
        n_envs=1 if vec_env == "dummy" else 4,
        memory=3,
        memory_pairs=50,
        target_accuracy=0.3,
        lam_lr=0.2,
        algo_kwargs={"learning_starts": 10},
    )
    run = train(config, tmp_path / "run")
    states = load_scorer_states(run)
    assert len(states) == 1
    frame = load_episodes(tmp_path).sort_values("episode")
    last = frame.iloc[-1]
    expected = adapt_lam(last["lam_used"], last["surrogate_accuracy"], 0.3, 0.2, 1.0)
    if vec_env == "dummy":  # one scorer: λ after the last recorded episode
        assert states[0]["lam"] == pytest.approx(expected)
    assert 0.0 <= states[0]["lam"] <= 1.0 and len(states[0]["memory"]["held"]) <= 3
    restored = _env(memory=3, target_accuracy=0.3, lam_lr=0.2)
    restored.scorer.restore(states[0])
    assert restored.lam == pytest.approx(states[0]["lam"])
