"""``sadrl reproduce all``: three reproductions of their own, every run trained once."""

from __future__ import annotations

import json

import pytest
from conftest import run_sadrl

from sadrl.errors import OutputError
from sadrl.experiments.all import PARTS, PRESETS, _link


def test_every_preset_names_a_preset_of_each_part():
    from sadrl.reproduce import experiment

    for preset in PRESETS.values():
        for name, part in preset.parts().items():
            assert part in experiment(name).presets


def test_the_opponents_folder_links_to_the_reused_parts_and_refuses_anything_else(tmp_path):
    (tmp_path / "agw").mkdir()
    (tmp_path / "sam").mkdir()
    _link(tmp_path)
    _link(tmp_path)  # again: the links are there already
    assert (tmp_path / "opponents" / "agw").resolve() == (tmp_path / "agw").resolve()
    (tmp_path / "opponents" / "sam").unlink()
    (tmp_path / "opponents" / "sam").mkdir()  # a folder of its own, not the SaM part
    with pytest.raises(OutputError, match="not a link"):
        _link(tmp_path)


def test_the_parts_are_reproductions_of_their_own_and_reuse_each_other(all_smoke):
    for name in PARTS:
        meta = json.loads((all_smoke / name / "reproduce.json").read_text())
        assert meta["experiment"] == name and meta["invocations"][-1]["finished"]
        assert (all_smoke / name / "report.md").is_file()
    assert (all_smoke / "opponents" / "agw").is_symlink()
    report = (all_smoke / "report.md").read_text()
    assert all(f"[{name}/report.md]" in report for name in PARTS)
    # the opponents study's grid-world and SaM agents are those parts' own runs: no
    # run folder was added beside them (a config of its own would have one)
    from sadrl.experiments import agw, sam
    from sadrl.training.run import run_name

    for name, exp in (("agw", agw), ("sam", sam)):
        found = {p.name for p in (all_smoke / name / "runs").iterdir() if "__seed" in p.name}
        preset = exp.PRESETS[PRESETS["smoke"].parts()[name]]
        assert found == {run_name(c) for c in exp.configs(preset, all_smoke / name)}
    again = run_sadrl("report", str(all_smoke / "agw"))
    assert again.returncode == 0, again.stderr
