"""A model loaded to predict only (``load_model(optimizer=False)``, the judge's): the
same weights and the same actions as the model loaded whole, without building torch's
optimizer."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th

from sadrl.errors import InvalidParameterError
from sadrl.experiments.agw import FAST_DQN_KWARGS, fast_config
from sadrl.training import make_vec_env
from sadrl.training.algorithms import PredictOnlyOptimizer, load_model, make_model
from sadrl.training.fast_dqn import LeanDQN


@pytest.mark.parametrize(
    ("algo", "kwargs"),
    [("dqn", {**FAST_DQN_KWARGS, "act_per_episode": True}), ("ppo", {"n_steps": 64})],
)
def test_the_predict_only_model_acts_as_the_whole_one(tmp_path, algo, kwargs):
    config = fast_config(seed=0, lam=0.5, episodes=1_000)
    venv = make_vec_env(config)
    make_model(algo, venv, seed=0, algo_kwargs=kwargs).save(tmp_path / "model.zip")
    whole = load_model(algo, tmp_path / "model.zip")
    lean = load_model(algo, tmp_path / "model.zip", optimizer=False)
    assert type(lean) is type(whole)
    assert isinstance(lean.policy.optimizer, PredictOnlyOptimizer)
    for key, value in whole.policy.state_dict().items():
        assert th.equal(lean.policy.state_dict()[key], value)
    obs = np.random.default_rng(0).uniform(-1, 1, (300, *venv.observation_space.shape))
    obs = obs.astype(np.float32)
    for deterministic in (True, False):
        th.manual_seed(1), np.random.seed(1)
        want = whole.predict(obs, deterministic=deterministic)[0]
        th.manual_seed(1), np.random.seed(1)
        assert np.array_equal(lean.predict(obs, deterministic=deterministic)[0], want)
    one = obs[0]
    assert np.array_equal(
        lean.predict(one, deterministic=True)[0], whole.predict(one, deterministic=True)[0]
    )
    if algo == "dqn":
        assert type(whole) is LeanDQN and whole.act_per_episode and not lean.act_per_episode
    with pytest.raises(InvalidParameterError, match="predict only"):
        lean.policy.optimizer.step()
    with pytest.raises(InvalidParameterError, match="optimizer must be"):
        load_model(algo, tmp_path / "model.zip", optimizer="no")
