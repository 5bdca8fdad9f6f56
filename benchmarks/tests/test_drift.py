"""benchmarks.drift: the probe leaves training as it was and counts drift only when the
network moves."""

from __future__ import annotations

import torch as th

from benchmarks.drift import DriftProbe
from sadrl.experiments.agw import FAST_DQN_KWARGS, fast_config
from sadrl.training import make_vec_env
from sadrl.training.algorithms import make_model

SMALL = {**FAST_DQN_KWARGS, "learning_starts": 200, "buffer_size": 5_000}


def _train(cls, steps: int = 1_500, **overrides):
    config = fast_config(seed=4, lam=0.8, episodes=1_000)
    kwargs = {**SMALL, **overrides}
    if cls is None:
        return make_model("dqn", make_vec_env(config), seed=4, algo_kwargs=kwargs).learn(steps)
    model = cls("MlpPolicy", make_vec_env(config), seed=4, device="cpu", verbose=0, **kwargs)
    return model.learn(steps)


def test_the_probe_trains_what_leandqn_trains():
    probe, plain = _train(DriftProbe), _train(None)
    assert probe._n_updates == plain._n_updates > 0
    for key, value in plain.policy.state_dict().items():
        assert th.equal(probe.policy.state_dict()[key], value), key
    shares = [share for share, _ in probe.episode_drift]
    assert shares and all(0.0 <= s <= 1.0 for s in shares)
    assert max(shares) > 0.0  # the network moves within some episode
    assert all(updates >= 0 for _, updates in probe.episode_drift)


def test_no_updates_no_drift():
    # past learning_starts, but no update before the run's end (SB3 trains once there)
    frozen = _train(DriftProbe, train_freq=10_000)
    assert frozen.episode_drift
    assert all(share == 0.0 and updates == 0 for share, updates in frozen.episode_drift)
