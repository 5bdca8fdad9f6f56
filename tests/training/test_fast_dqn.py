"""LeanDQN (the fast path's DQN) makes SB3's DQN updates exactly, saves as SB3's DQN."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch as th
from stable_baselines3 import DQN
from stable_baselines3.common.logger import Logger

from sadrl.errors import InvalidParameterError
from sadrl.experiments.agw import DQN_KWARGS, FAST_DQN_KWARGS, fast_config
from sadrl.training import TrainConfig, make_vec_env
from sadrl.training.algorithms import LEAN_FLAG, load_model, make_model
from sadrl.training.fast_dqn import LeanDQN, lean_supported

#: the fast path's settings, with a shorter warm-up so that the tests train soon
SMALL = {**FAST_DQN_KWARGS, "learning_starts": 200, "buffer_size": 5_000}


def _fast(seed: int = 0, steps: int = 0, **overrides) -> DQN:
    """A fast-path model trained ``steps`` (built and trained at once: building seeds
    numpy's global generator, which SB3's replay sampling and ε-greedy draw from)."""
    config = fast_config(seed=seed, lam=0.5, episodes=1_000)
    model = make_model("dqn", make_vec_env(config), seed=seed, algo_kwargs={**SMALL, **overrides})
    return model.learn(steps) if steps else model


def _params(model: DQN) -> dict[str, th.Tensor]:
    return {k: v.clone() for k, v in model.policy.state_dict().items()}


def _assert_same_state(a: DQN, b: DQN) -> None:
    pa, pb = a.policy.state_dict(), b.policy.state_dict()
    assert pa.keys() == pb.keys()
    for key in pa:
        th.testing.assert_close(pa[key], pb[key], rtol=1e-6, atol=1e-7, msg=key)
    sa, sb = a.policy.optimizer.state_dict(), b.policy.optimizer.state_dict()
    assert sa["state"].keys() == sb["state"].keys()
    for key, state in sa["state"].items():
        for name in ("step", "exp_avg", "exp_avg_sq"):
            th.testing.assert_close(state[name], sb["state"][key][name], rtol=1e-6, atol=1e-7)


def test_every_dqn_is_lean_unless_told_otherwise():
    fast = fast_config(seed=0, lam=0.5, episodes=10)
    assert LEAN_FLAG not in fast.algo_kwargs  # not a setting: run names stay as they were
    model = make_model("dqn", make_vec_env(fast), seed=0, algo_kwargs=fast.algo_kwargs)
    assert type(model) is LeanDQN and lean_supported(model)
    paper = TrainConfig.from_flat(env=fast.env, algo="dqn", timesteps=100, algo_kwargs=DQN_KWARGS)
    assert type(make_model("dqn", make_vec_env(paper), seed=0, algo_kwargs=DQN_KWARGS)) is LeanDQN
    sb3 = {**DQN_KWARGS, LEAN_FLAG: False}
    assert type(make_model("dqn", make_vec_env(paper), seed=0, algo_kwargs=sb3)) is DQN
    assert sb3[LEAN_FLAG] is False  # make_model leaves the config's dict alone


def test_the_flag_is_a_dqn_option():
    config = TrainConfig.from_flat(timesteps=64)
    with pytest.raises(InvalidParameterError, match=LEAN_FLAG):
        make_model("ppo", make_vec_env(config), seed=0, algo_kwargs={LEAN_FLAG: True})


def test_one_train_call_makes_sb3s_update_on_the_same_samples():
    sb3 = _fast(steps=600, lean_update=False)
    lean = _fast(lean_update=True)
    lean.set_logger(sb3.logger)
    lean.policy.load_state_dict(sb3.policy.state_dict())
    lean.policy.optimizer.load_state_dict(copy.deepcopy(sb3.policy.optimizer.state_dict()))
    lean.replay_buffer = copy.deepcopy(sb3.replay_buffer)
    lean._current_progress_remaining = sb3._current_progress_remaining
    lean._n_updates = sb3._n_updates
    target = {k: v.clone() for k, v in lean.q_net_target.state_dict().items()}
    for _ in range(3):
        draws = np.random.get_state()
        sb3.train(gradient_steps=4, batch_size=64)
        after_sb3 = np.random.get_state()
        np.random.set_state(draws)
        lean.train(gradient_steps=4, batch_size=64)
        # the same replay draws, in the same order
        assert np.array_equal(np.random.get_state()[1], after_sb3[1])
        _assert_same_state(sb3, lean)
    assert lean._n_updates == sb3._n_updates
    for key, value in lean.q_net_target.state_dict().items():  # fixed within train()
        assert th.equal(value, target[key])


def test_a_run_trains_as_sb3s_dqn_does():
    sb3 = _fast(steps=1_200, lean_update=False)
    lean = _fast(steps=1_200, lean_update=True)
    assert type(lean) is LeanDQN and lean._n_updates == sb3._n_updates > 0
    _assert_same_state(sb3, lean)
    for name in ("observations", "actions", "rewards", "dones"):
        assert np.array_equal(getattr(sb3.replay_buffer, name), getattr(lean.replay_buffer, name))


def test_same_seed_same_model():
    a = _fast(seed=3, steps=800)
    b = _fast(seed=3, steps=800)
    for key, value in _params(a).items():
        assert th.equal(value, _params(b)[key])


def test_a_saved_model_loads_with_sb3_and_continues(tmp_path):
    model = _fast(steps=600)
    model.save(tmp_path / "model.zip")
    obs = model.get_env().reset()
    actions, _ = model.predict(obs, deterministic=True)
    loaded = DQN.load(tmp_path / "model.zip", device="cpu")
    assert type(loaded) is DQN
    assert np.array_equal(loaded.predict(obs, deterministic=True)[0], actions)
    for key, value in model.policy.state_dict().items():
        assert th.equal(loaded.policy.state_dict()[key], value)
    state, saved = model.policy.optimizer.state_dict(), loaded.policy.optimizer.state_dict()
    for key in state["state"]:
        for name in ("step", "exp_avg", "exp_avg_sq"):
            assert th.equal(saved["state"][key][name], state["state"][key][name])
    assert type(load_model("dqn", tmp_path / "model.zip", **{LEAN_FLAG: False})) is DQN
    # through sadrl: a LeanDQN that trains on, as SB3's DQN would
    venv = model.get_env()
    lean = load_model("dqn", tmp_path / "model.zip", env=venv)
    sb3 = load_model("dqn", tmp_path / "model.zip", env=venv, **{LEAN_FLAG: False})
    assert type(lean) is LeanDQN and type(sb3) is DQN
    for m in (lean, sb3):
        m.replay_buffer = copy.deepcopy(model.replay_buffer)
        m.set_logger(Logger(None, []))
    draws = np.random.get_state()
    sb3.train(gradient_steps=4, batch_size=64)
    np.random.set_state(draws)
    lean.train(gradient_steps=4, batch_size=64)
    _assert_same_state(sb3, lean)


def test_an_unsupported_network_falls_back_to_sb3s_train():
    model = _fast(policy_kwargs={"net_arch": [16], "activation_fn": th.nn.Tanh})
    assert type(model) is LeanDQN and not lean_supported(model)
    before = _params(model)
    model.learn(400)  # SB3's train(): its own update, no flat buffers
    assert model._n_updates > 0
    assert any(not th.equal(v, before[k]) for k, v in _params(model).items())


def _greedy(model: DQN, obs: np.ndarray) -> np.ndarray:
    with th.no_grad():
        return model.q_net(th.as_tensor(obs)).argmax(dim=1).numpy()


def test_act_per_episode_acts_with_each_episodes_first_network():
    model = _fast(steps=300, act_per_episode=True)  # past learning_starts: predict acts
    model.exploration_rate = 0.0
    model._in_rollout = True  # as SB3's _sample_action calls predict
    n = model.n_envs
    obs = np.random.default_rng(0).random((n, *model.observation_space.shape), dtype=np.float32)
    model._episode_fresh[:] = True  # every env begins an episode at its next action
    first = model.predict(obs)[0]
    assert np.array_equal(first, _greedy(model, obs))
    with th.no_grad():  # the network moves on (an update), within everyone's episode
        for p in model.q_net.parameters():
            p.add_(th.randn(p.shape, generator=th.Generator().manual_seed(1)))
    moved = _greedy(model, obs)
    assert not np.array_equal(moved, first)
    assert np.array_equal(model.predict(obs)[0], first)  # still the episodes' network
    assert np.array_equal(model.predict(obs, deterministic=True)[0], moved)  # evaluation
    # env 3's episode ends: its next episode acts with the moved network, the rest not
    dones = np.zeros(n, dtype=bool)
    dones[3] = True
    actions = np.zeros((n, 1), dtype=np.int64)
    model._store_transition(
        model.replay_buffer, actions, obs, np.zeros(n), dones, [{} for _ in range(n)]
    )
    expected = first.copy()
    expected[3] = moved[3]
    assert np.array_equal(model.predict(obs)[0], expected)
    # an observation it cannot act on per env is an error, not the current network
    with pytest.raises(InvalidParameterError, match="act_per_episode"):
        model.predict(obs.astype(np.float64))
    # outside the rollout (evaluation, sampled or greedy) it acts with the current network
    model._in_rollout = False
    assert np.array_equal(model.predict(obs)[0], moved)
    assert np.array_equal(model.predict(obs[0])[0], moved[0])


def test_act_per_episode_acts_per_episode_only_in_the_rollout():
    model = _fast(act_per_episode=True)
    calls = []
    original = model.predict

    def spy(*args, **kwargs):
        calls.append(model._in_rollout)
        return original(*args, **kwargs)

    model.predict = spy
    model.learn(400)  # past learning_starts: SB3's rollout asks predict for the actions
    assert calls and all(calls) and model._in_rollout is False


def test_act_per_episode_trains_reproducibly_and_differs_from_the_default():
    a = _fast(seed=2, steps=1_200, act_per_episode=True)
    b = _fast(seed=2, steps=1_200, act_per_episode=True)
    for key, value in _params(a).items():
        assert th.equal(value, _params(b)[key])
    default = _fast(seed=2, steps=1_200)
    assert a._n_updates == default._n_updates  # the same updates, other episodes
    assert not np.array_equal(a.replay_buffer.actions, default.replay_buffer.actions)


@pytest.mark.parametrize(
    ("algo", "kwargs"),
    [
        ("dqn", {"act_per_episode": True, LEAN_FLAG: False}),
        ("dqn", {"act_per_episode": "yes"}),
        ("dqn", {"act_per_episode": True, "policy_kwargs": {"activation_fn": th.nn.Tanh}}),
        ("ppo", {"act_per_episode": True}),
    ],
)
def test_act_per_episode_needs_the_lean_path(algo, kwargs):
    config = fast_config(seed=0, lam=0.5, episodes=10)
    with pytest.raises(InvalidParameterError, match="act_per_episode"):
        make_model(algo, make_vec_env(config), seed=0, algo_kwargs={**SMALL, **kwargs})


def test_another_sb3_release_falls_back_to_sb3s_update_with_one_warning(monkeypatch):
    import subprocess
    import sys

    from sadrl.training import fast_dqn

    assert fast_dqn.sb3_verified("2.9.2") and not fast_dqn.sb3_verified("2.10.0")
    monkeypatch.setattr(fast_dqn, "_SB3_OK", False)
    assert not lean_supported(_fast())  # trains with SB3's own update
    code = (
        "import warnings, stable_baselines3\n"
        "stable_baselines3.__version__ = '3.0.0'\n"
        "with warnings.catch_warnings(record=True) as seen:\n"
        "    warnings.simplefilter('always')\n"
        "    import sadrl.training.fast_dqn as f\n"
        "assert not f._SB3_OK\n"
        "lines = [str(w.message) for w in seen if 'LeanDQN' in str(w.message)]\n"
        "assert len(lines) == 1 and '\\n' not in lines[0], lines\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
