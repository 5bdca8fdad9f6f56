"""The objectives' bad settings through the CLI: one line on stderr, exit 2, nothing written."""

from __future__ import annotations

import pytest

from sadrl.cli import main

DECOY = ["--env", "sadrl/DecoyGridWorld-v0", "--timesteps", "300", "--reward", "additive"]


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--env", "sadrl/AdversarialGridWorld-v0", "--objective", "ambiguity"], "candidate"),
        ([*DECOY, "--objective", "exaggeration", "--beta", "-1"], "beta"),
        ([*DECOY, "--score-on", "greedy"], "score_on"),
        ([*DECOY, "--objective", "info-reg", "--algo", "dqn"], "PPO only"),
        (["--env", "CartPole-v1", "--objective", "info-reg", "--reward", "additive"], "goal"),
    ],
)
def test_bad_objective_settings_are_one_line_and_write_nothing(capsys, tmp_path, argv, needle):
    out = tmp_path / "run"
    try:
        code = main(["train", *argv, "--out", str(out), "--no-progress"])
    except SystemExit as stop:
        code = stop.code
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sadrl: error:") and needle in lines[0], err
    assert not out.exists()
