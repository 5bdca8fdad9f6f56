"""Evaluation: common episode seeds, and batched evaluation equal to the single env's."""

from __future__ import annotations

import numpy as np
import pandas as pd

from sadrl.baselines import ConstantPolicy, RandomPolicy
from sadrl.envs.sharks_minnows import SharksAndMinnowsEnv
from sadrl.runtime.evaluation import EVAL_FILE, evaluate_model, evaluate_run, record_gif
from sadrl.training import TrainConfig, train

SAM = TrainConfig.from_flat(env="sadrl/SharksAndMinnows-v0", algo="ppo", lam=0.5)


def test_batched_evaluation_replays_the_single_env_episodes():
    env = SharksAndMinnowsEnv()
    straight = ConstantPolicy(env.observation_space, np.array([1.0, 0.0], np.float32))
    cols = ["task_outcome", "length", "surrogate_accuracy", "action_entropy"]
    batched = evaluate_model(straight, SAM.replace(vec_env="native"), 12)
    single = evaluate_model(straight, SAM, 12)
    pd.testing.assert_frame_equal(batched[cols], single[cols])
    # a constant policy is modelled perfectly
    assert (batched["surrogate_accuracy"] == 1.0).all()


def test_random_policy_handles_batches():
    env = SharksAndMinnowsEnv()
    policy = RandomPolicy(env.observation_space, env.action_space, seed=0)
    actions, _ = policy.predict(np.zeros((5, 12), np.float32))
    assert actions.shape == (5, 2)
    assert policy.predict(np.zeros(12, np.float32))[0].shape == (2,)


def test_checkpoints_are_saved_and_evaluated(tmp_path):
    config = TrainConfig.from_flat(
        env="sadrl/AdversarialGridWorld-v0",
        algo="dqn",
        lam=0.5,
        timesteps=5000,
        episodes=12,
        checkpoints=3,
        algo_kwargs={"policy_kwargs": {"net_arch": [8]}, "learning_starts": 50},
    )
    run = train(config, tmp_path / "run")
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == [
        "ckpt01.zip",
        "ckpt02.zip",
        "ckpt03.zip",
    ]
    frame = pd.read_parquet(evaluate_run(run, 4, checkpoints=True))
    assert frame.groupby("checkpoint").size().to_dict() == {1: 4, 2: 4, 3: 4}
    assert (frame["phase"] == "eval").all()
    assert (run / EVAL_FILE).is_file()

    from PIL import Image

    gif = Image.open(record_gif(run, tmp_path / "episode.gif"))
    assert gif.format == "GIF" and gif.n_frames >= 2


def test_stochastic_evaluation_is_reproducible_and_measures_policy_entropy(tmp_path):
    config = TrainConfig.from_flat(
        env="sadrl/SharksAndMinnows-v0",
        algo="ppo",
        lam=0.5,
        vec_env="native",
        n_envs=4,
        timesteps=256,
        algo_kwargs={"n_steps": 64, "batch_size": 64, "policy_kwargs": {"net_arch": [8]}},
    )
    run = train(config, tmp_path / "ppo")
    from sadrl.runtime.evaluation import load_run_model

    cfg, model = load_run_model(run)
    a = evaluate_model(model, cfg, 6, deterministic=False)
    b = evaluate_model(model, cfg, 6, deterministic=False)
    pd.testing.assert_frame_equal(a, b)
    # PPO's Gaussian has a state-independent std: its entropy is log(2πe σ²)/2 per dimension
    log_std = model.policy.log_std.detach().numpy()
    expected = float(np.sum(0.5 * np.log(2 * np.pi * np.e) + log_std))
    assert np.allclose(a["policy_entropy"], expected, atol=1e-5)


def test_fast_grid_world_runs_are_evaluated_on_the_common_single_env_episodes():
    import gymnasium as gym

    from sadrl.baselines import ConstantPolicy
    from sadrl.experiments.agw import fast_config
    from sadrl.runtime.evaluation import evaluate_model
    from sadrl.training.config import TrainConfig

    env = gym.make("sadrl/AdversarialGridWorld-v0")
    policy = ConstantPolicy(env.observation_space, np.int64(1))
    fast = evaluate_model(policy, fast_config(seed=0, lam=0.5, episodes=10), 20)
    plain = evaluate_model(
        policy, TrainConfig.from_flat(env="sadrl/AdversarialGridWorld-v0", algo="dqn", lam=0.5), 20
    )
    assert fast["length"].tolist() == plain["length"].tolist()
