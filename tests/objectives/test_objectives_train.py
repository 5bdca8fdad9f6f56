"""Every objective trains through ``sadrl train``'s path on the decoy world, in a few
hundred steps, and records what it computed (the default tier's smoke of each)."""

from __future__ import annotations

import pandas as pd
import pytest

from sadrl.training.config import TrainConfig
from sadrl.training.run import train

CASES = {
    "sad": ({"algo": "dqn", "lam": 0.5}, "deception"),
    "sad on the mode": ({"algo": "dqn", "lam": 0.5, "score_on": "mode"}, "mode_agreement"),
    "ambiguity": ({"algo": "dqn", "objective": "ambiguity", "beta": 0.05}, "objective_return"),
    "exaggeration": ({"algo": "ppo", "objective": "exaggeration", "beta": 0.05}, "p_real_mean"),
    "info-reg": ({"algo": "ppo", "objective": "info-reg", "beta": 0.5}, "deception"),
}


@pytest.mark.parametrize("case", CASES)
def test_each_objective_trains_and_records_its_figures(tmp_path, case):
    options, column = CASES[case]
    kwargs = (
        {"learning_starts": 64} if options["algo"] == "dqn" else {"n_steps": 32, "batch_size": 64}
    )
    config = TrainConfig.from_flat(
        env="sadrl/DecoyGridWorld-v0",
        env_kwargs={"decoys": 1},
        reward="additive",
        timesteps=256,
        vec_env="native",
        n_envs=4,
        seed=0,
        algo_kwargs=kwargs,
        **{"lam": 0.0, **options},
    )
    train(config, tmp_path / "run")
    episodes = pd.read_parquet(tmp_path / "run" / "episodes.parquet")
    assert len(episodes) > 0 and episodes[column].notna().all()
