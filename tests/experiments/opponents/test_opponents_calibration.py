"""The opponents study's calibration: which opponent strength each domain is studied at,
and a calibration file from older code completed part by part."""

from __future__ import annotations

import json

import pandas as pd

from sadrl.experiments.opponents import (
    CALIBRATION_FILE,
    LEARNING_RULE,
    PRESETS,
    SAM_LEARNING,
    calibrate,
    calibration,
    choose_strength,
    missing,
    missing_parts,
)
from sadrl.experiments.opponents.calibration import PARTS
from sadrl.runtime.executors import SerialExecutor


def test_choose_strength_takes_the_weakest_that_reaches_the_target():
    rows = pd.DataFrame(
        [
            {"level": [p, k], "seed": s, "exploitability": e}
            for (p, k), e in (((0.15, 1), 0.05), ((0.5, 1), 0.3), ((1.0, 1), 0.5))
            for s in range(3)
        ]
    )
    assert choose_strength(rows, "agw") == ((0.5, 1), choose_strength(rows, "agw")[1], True)
    weak = rows.assign(exploitability=rows["exploitability"] / 10)
    level, _, met = choose_strength(weak, "agw")
    assert level == (1.0, 1) and not met  # none reaches it: the largest, said so
    sharks = pd.DataFrame(
        [{"level": [v], "seed": 0, "lead": w} for v, w in ((0.6, 0.9), (0.8, 0.45), (1.0, 0.0))]
    )
    assert choose_strength(sharks, "sam")[0] == (0.8,) and choose_strength(sharks, "sam")[2]


def _learning_rows(wins):
    return pd.DataFrame(
        [
            {"domain": "sam", "part": "sam_learning", "level": [v], "seed": s, "learning": w}
            for v, w in wins
            for s in range(2)
        ]
    )


def test_the_learning_shark_speed_is_the_one_nearest_half_ties_to_the_faster():
    level, rule, met = choose_strength(
        _learning_rows([(0.5, 0.9), (0.7, 0.55), (1.0, 0.05)]), SAM_LEARNING
    )
    assert level == (0.7,) and met and rule == LEARNING_RULE
    assert "nearest 0.5" in rule and "ties to the faster" in rule
    # 0.25 and 0.75 are equally far from 0.5: the faster speed
    assert choose_strength(_learning_rows([(0.6, 0.75), (0.9, 0.25)]), SAM_LEARNING)[0] == (0.9,)
    # a float tie (0.7 − 0.5 != 0.5 − 0.3 in binary) is a tie too
    assert choose_strength(_learning_rows([(0.6, 0.7), (0.9, 0.3)]), SAM_LEARNING)[0] == (0.9,)
    # caught nearly always at every speed: the nearest, but not met (outside [0.2, 0.8])
    level, _, met = choose_strength(_learning_rows([(0.7, 0.1), (1.0, 0.02)]), SAM_LEARNING)
    assert level == (0.7,) and not met
    assert choose_strength(_learning_rows([(0.7, 0.2), (1.0, 0.0)]), SAM_LEARNING)[2]  # edge


def _fake_task(task):
    """A calibration row without a run: the win rate falls with the speed."""
    row = {"domain": task.domain, "part": task.part or task.domain, "seed": 0}
    row["level"] = list(task.level)
    if task.part == SAM_LEARNING:
        row["learning"] = 1.0 - task.level[0]
    elif task.domain == "agw":
        row |= {"static": 0.9, "learning": 0.5, "exploitability": 0.4}
    else:
        row["lead"] = 0.5
    return row


def test_an_older_calibration_file_gets_only_the_learning_shark_computed(tmp_path, monkeypatch):
    preset = PRESETS["smoke"]
    old = {
        "rows": [{"domain": "sam", "seed": 0, "level": [0.7], "lead": 0.4}],
        "agw": {"level": [1.0, 1], "rule": "weakest", "met": True},
        "sam": {"level": [0.7], "rule": "nearest 0.5", "met": True},
    }
    (tmp_path / CALIBRATION_FILE).write_text(json.dumps(old))
    assert missing_parts(tmp_path) == [SAM_LEARNING]
    assert missing(tmp_path, preset)[-1] == CALIBRATION_FILE  # not complete yet
    seen = []
    monkeypatch.setattr(calibration, "calibration_task", lambda t: seen.append(t) or _fake_task(t))
    result = calibrate(tmp_path, preset, SerialExecutor(), progress=False)
    baselines = len(calibration.baseline_runs(tmp_path, preset, "sam"))
    assert len(seen) == len(preset.speeds) * baselines  # the missing part's tasks only
    assert {t.part for t in seen} == {SAM_LEARNING} and {t.domain for t in seen} == {"sam"}
    assert {t.warmup for t in seen} == {preset.warmup}  # with the study's warm-up
    assert {t.level for t in seen} == {(v,) for v in preset.speeds}
    on_disk = json.loads((tmp_path / CALIBRATION_FILE).read_text())
    assert on_disk == result
    assert on_disk["agw"] == old["agw"] and on_disk["sam"] == old["sam"]  # kept as they were
    assert on_disk["rows"][0] == old["rows"][0] and len(on_disk["rows"]) == 1 + len(seen)
    # smoke speeds 0.7 and 1.0: win rates 0.3 and 0.0, the nearest 0.5 is 0.7
    assert on_disk[SAM_LEARNING] == {"level": [0.7], "rule": LEARNING_RULE, "met": True}
    assert missing_parts(tmp_path) == []
    seen.clear()
    assert calibrate(tmp_path, preset, SerialExecutor(), progress=False) == result
    assert seen == []  # complete: nothing run


def test_a_fresh_calibration_runs_every_part(tmp_path, monkeypatch):
    preset = PRESETS["smoke"]
    seen = []
    monkeypatch.setattr(calibration, "calibration_task", lambda t: seen.append(t) or _fake_task(t))
    result = calibrate(tmp_path, preset, SerialExecutor(), progress=False)
    assert set(result) == {"rows", *PARTS}
    parts = [t.part or t.domain for t in seen]
    assert parts == sorted(parts, key=list(PARTS).index)  # AGW, SaM lead, SaM learning
    assert {t.warmup for t in seen if t.part == "" and t.domain == "sam"} == {0}
