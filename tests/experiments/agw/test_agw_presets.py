"""The grid world's presets and training paths: the paper's scale, and every path's
updates per transition."""

from __future__ import annotations

from dataclasses import replace

import pytest

from sadrl.errors import UnknownNameError
from sadrl.experiments import agw
from sadrl.experiments.agw import PRESETS, configs


def test_paper_preset_is_the_papers_scale():
    paper = PRESETS["paper"]
    assert len(paper.lams) == 9 and len(paper.seeds) >= 5 and paper.episodes >= 3000
    cfgs = configs(paper)
    assert len(cfgs) == 45 and {c.algo for c in cfgs} == {"dqn"}
    assert cfgs[0].algo_kwargs["learning_rate"] == 1e-3
    assert cfgs[0].algo_kwargs["policy_kwargs"] == {"net_arch": [64, 64]}


def _updates_per_transition(config) -> float:
    kwargs = config.algo_kwargs
    return kwargs["gradient_steps"] / (kwargs["train_freq"] * config.n_envs)


def test_every_training_path_keeps_the_paper_paths_updates_per_transition():
    paper = configs(PRESETS["paper"])
    assert paper[0].n_envs == 1 and _updates_per_transition(paper[0]) == 0.25
    for name, path in agw.PATHS.items():
        preset = replace(PRESETS["paper"], path=name)
        cfgs = configs(preset)
        assert [(c.lam, c.seed) for c in cfgs] == [(c.lam, c.seed) for c in paper]
        assert {c.n_envs for c in cfgs} == {path.n_envs}
        assert _updates_per_transition(cfgs[0]) == 0.25, name
        frozen = cfgs[0].algo_kwargs.get("act_per_episode", False)
        assert frozen == name.endswith("-episode")
        # everything else is the paper path's DQN
        drop = ("train_freq", "gradient_steps", "act_per_episode")
        rest = {k: v for k, v in cfgs[0].algo_kwargs.items() if k not in drop}
        assert rest == {k: v for k, v in agw.DQN_KWARGS.items() if k not in drop}


def test_the_fast_preset_is_the_fast_config():
    fast = configs(PRESETS["paper-fast"])
    assert fast[0] == agw.fast_config(seed=0, lam=0.0, episodes=3000)


def test_an_unknown_training_path_is_a_named_error():
    with pytest.raises(UnknownNameError, match="fast-episode"):
        configs(replace(PRESETS["smoke"], path="warp"))
