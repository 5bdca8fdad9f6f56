"""The opponents study's runs: the co-adaptive copies of the domains' agents."""

from __future__ import annotations

from sadrl.experiments.opponents import EXPLOITING, PRESETS, coadaptive_configs


def test_coadaptive_configs_switch_on_the_learning_opponent(tmp_path):
    cfgs = coadaptive_configs("sam", PRESETS["paper"], tmp_path)
    assert sorted({c.lam for c in cfgs}) == [0.0, 0.5]
    assert all(c.env_kwargs == EXPLOITING[c.env] for c in cfgs)
    assert all(c.init_model.startswith(str(tmp_path / "sam" / "base")) for c in cfgs)
