"""The collapse study's variants: each changes one thing of the committed set-up."""

from __future__ import annotations

from sadrl.experiments import collapse as av
from sadrl.experiments.agw import FAST_DQN_KWARGS


def test_each_variant_changes_one_thing():
    base = av.variant_config(av.VARIANTS[0], 0.8, 1, 3000)
    assert base.vec_env == "native" and base.algo_kwargs == FAST_DQN_KWARGS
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
