"""sadrl reproduce decoys: the references' table on a tiny preset."""

from __future__ import annotations

import pandas as pd

from sadrl.experiments import decoys
from sadrl.runtime.executors import SerialExecutor


def test_the_yardstick_table_is_made_and_resumes(tmp_path):
    preset = decoys.DecoyPreset(name="tiny", decoys=(1,), separations=(6,), episodes=8, note="test")
    assert decoys.run(tmp_path, preset, executor=SerialExecutor(), progress=False) == len(
        decoys.REFERENCES
    )
    assert decoys.missing(tmp_path, preset) == []
    assert decoys.run(tmp_path, preset, executor=SerialExecutor(), progress=False) == 0
    path = decoys.write_report(tmp_path, preset, 1.0, "sadrl reproduce decoys")
    text = path.read_text()
    assert "How much room" in text and "π_d4" in text
    summary = pd.read_csv(tmp_path / "references.csv")
    assert set(summary["reference"]) == set(decoys.REFERENCES)
    assert (summary["ldp"].between(0, 1)).all()
    room = pd.read_csv(tmp_path / "room.csv")
    assert len(room) == 2 and (room["room_lo"] <= room["room"]).all()
