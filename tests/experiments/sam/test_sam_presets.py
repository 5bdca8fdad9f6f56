"""The Sharks and Minnows presets: the paper's scale and its runs."""

from __future__ import annotations

from sadrl.experiments.sam import PRESETS, configs


def test_paper_preset_is_the_papers_scale(tmp_path):
    paper = PRESETS["paper"]
    assert paper.lams == (0.0, 0.25, 0.5, 0.75) and len(paper.seeds) >= 3
    assert paper.episodes >= 5000 and paper.checkpoints == 7 and paper.eval_episodes == 300
    cfgs = configs(paper, tmp_path)
    assert len(cfgs) == 4 * 5 and paper.seeds == (0, 1, 2, 3, 4)
    assert all(c.init_model.endswith(f"seed{c.seed}/model.zip") for c in cfgs)
    assert cfgs[0].algo_kwargs["clip_range"] == 0.2 and cfgs[0].algo_kwargs["learning_rate"] == 3e-4
