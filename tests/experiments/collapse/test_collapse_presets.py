"""The collapse study's variants: each changes one thing of the committed set-up."""

from __future__ import annotations

from sadrl.experiments import collapse as av
from sadrl.experiments.agw import FAST_DQN_KWARGS
from sadrl.training.fast_dqn import EPISODE_POLICY_FLAG


def test_each_variant_changes_one_thing():
    base = av.variant_config(av.VARIANTS[0], 0.8, 1, 3000)
    # the drift-free path: 16 arenas, each acting a whole episode with one network
    assert base.vec_env == "native" and base.n_envs == 16
    assert base.algo_kwargs == {**FAST_DQN_KWARGS, EPISODE_POLICY_FLAG: True}
    changed = {}
    for v in av.VARIANTS[1:]:
        c = av.variant_config(v, 0.8, 1, 3000)
        diff = {k for k, val in c.to_dict().items() if val != base.to_dict()[k]}
        changed[v.name] = diff
    assert changed["additive"] == changed["task-timed"] == {"reward"}
    assert changed["eps-0.2"] == changed["timeout-terminal"] == {"algo_kwargs"}
    assert changed["no-time"] == {"env_kwargs"}
    assert changed["ppo"] == {"algo", "algo_kwargs"}
    assert changed["budget-2x"] == {"episodes", "timesteps", "algo_kwargs"}
    two = av.variant_config(av.VARIANTS_BY_NAME["budget-2x"], 0.8, 1, 3000)
    # ε decays over the same number of steps as in the committed set-up
    assert two.episodes == 6000
    assert (
        two.algo_kwargs["exploration_fraction"] * two.timesteps
        == FAST_DQN_KWARGS["exploration_fraction"] * base.timesteps
    )


def test_every_dqn_variant_acts_per_episode_and_ppo_does_not_get_the_flag():
    for v in av.VARIANTS:
        c = av.variant_config(v, 0.5, 0, 100)
        assert c.algo_kwargs.get(EPISODE_POLICY_FLAG, False) is (c.algo == "dqn"), v.name
