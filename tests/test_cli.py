"""The sadrl command: help, envs, train, and one-line errors with exit code 2."""

from __future__ import annotations

import pandas as pd
import pytest
from conftest import run_main as run_cli
from conftest import run_sadrl

from sadrl.cli import main


def test_help_lists_the_commands():
    result = run_sadrl("--help")  # the real entry point, in a fresh interpreter
    assert result.returncode == 0
    assert "train" in result.stdout and "envs" in result.stdout


def test_envs_lists_environments_and_presets(capsys):
    assert main(["envs"]) == 0
    out = capsys.readouterr().out
    assert "sadrl/AdversarialGridWorld-v0" in out and "sadrl/SharksAndMinnows-v0" in out
    for name in ("tree", "regression-tree", "random-forest", "knn", "linear", "mlp"):
        assert name in out
    assert "adversaries" in out and "sequence" in out


def test_train_leaves_a_run_folder(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(
        [
            "train",
            "--env",
            "CartPole-v1",
            "--algo",
            "ppo",
            "--lam",
            "0.5",
            "--reward",
            "additive",
            "--timesteps",
            "200",
            "--out",
            str(out),
            "--no-progress",
            "--algo-kwargs",
            '{"n_steps": 64, "batch_size": 32}',
        ]
    )
    assert code == 0
    frame = pd.read_parquet(out / "episodes.parquet")
    assert len(frame) > 0 and (out / "model.zip").is_file()


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--lam", "-1"], "lam"),
        (["--reward", "paper", "--lam", "1.5"], "lam must be in [0, 1]"),
        (["--env", "NoSuchEnv-v0"], "unknown environment"),
        (["--algo", "ddpg"], "unknown algorithm"),
        (["--surrogate", "svm"], "unknown surrogate"),
        (["--surrogate", "regression-tree"], "cannot predict discrete"),
        (["--algo", "td3"], "Box action space"),
        (["--timesteps", "-3"], "timesteps"),
        (["--timesteps", "many"], "invalid int"),
        (["--algo-kwargs", "{oops"], "JSON"),
        (["--reward", "paper"], "task_outcome"),
    ],
)
def test_train_errors_are_one_line_with_exit_code_2(args, needle, tmp_path):
    base = [
        "train",
        "--env",
        "CartPole-v1",
        "--reward",
        "additive",
        "--timesteps",
        "100",
        "--no-progress",
        "--algo-kwargs",
        '{"n_steps": 64, "batch_size": 32}',
        "--out",
        str(tmp_path / "run"),
    ]
    result = run_cli(*base, *args)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sadrl: error:"), result.stderr
    assert needle in lines[0]
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "run").exists()


def test_unwritable_out_and_existing_out(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    result = run_cli("train", "--reward", "additive", "--out", str(blocker / "run"))
    assert result.returncode == 2 and "cannot write" in result.stderr
    existing = tmp_path / "existing"
    existing.mkdir()
    (existing / "a.txt").write_text("keep")
    result = run_cli("train", "--reward", "additive", "--out", str(existing))
    assert result.returncode == 2 and "refusing to overwrite" in result.stderr
    assert (existing / "a.txt").read_text() == "keep"


def test_missing_subcommand_is_a_one_line_error():
    result = run_cli()
    assert result.returncode == 2 and result.stderr.count("\n") == 1


@pytest.mark.parametrize(
    "args,needle",
    [
        (["reproduce", "chess", "--out", "x"], "invalid choice"),
        (["reproduce", "agw", "--preset", "huge", "--out", "x"], "unknown preset"),
        (["evaluate", "/nonexistent/runs"], "no finished run folders"),
        (["report", "/nonexistent/out"], "not a reproduction folder"),
        (["analyze", "entropy", "/nonexistent/runs"], "no evaluation episodes"),
        (["sweep", "--lams", "0,x", "--out", "x"], "comma-separated numbers"),
    ],
)
def test_other_commands_fail_with_one_line(args, needle):
    result = run_cli(*args)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and needle in result.stderr, result.stderr


def test_evaluate_adversaries_writes_the_table_and_rejects_unknown_names(tmp_path):
    from sadrl.training import train
    from sadrl.training.config import TrainConfig

    run = tmp_path / "run"
    train(
        TrainConfig.from_flat(
            env="sadrl/AdversarialGridWorld-v0",
            algo="dqn",
            lam=0.0,
            timesteps=300,
            algo_kwargs={"learning_starts": 100},
        ),
        run,
    )
    bad = run_cli("evaluate", str(run), "--adversaries", "--adversary", "oracle")
    assert bad.returncode == 2 and "unknown adversary 'oracle'" in bad.stderr
    assert "Traceback" not in bad.stderr
    ok = run_cli(
        "evaluate",
        str(run),
        "--adversaries",
        "--episodes",
        "12",
        "--adversary",
        "tree-3",
        "--adversary",
        "sequence",
    )
    assert ok.returncode == 0, ok.stderr
    table = pd.read_csv(run / "adversaries.csv")
    assert list(table["adversary"]) == ["tree-3", "sequence", "per-episode surrogate"]
    assert "sequence" in ok.stdout


def _tiny_toml(path, **extra):
    lines = [
        'env = "sadrl/AdversarialGridWorld-v0"',
        'algo = "dqn"',
        "lam = 0.25",
        "timesteps = 300",
        "episodes = 5",
        *[f"{k} = {v}" for k, v in extra.items()],
        "[algo-kwargs]",
        "learning_starts = 50",
        "buffer_size = 500",
    ]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_train_reads_a_config_file_and_flags_override_it(tmp_path):
    import json

    from sadrl.training import TrainConfig

    toml = _tiny_toml(tmp_path / "run.toml", seed=3)
    out = tmp_path / "run"
    code = main(
        ["train", "--config", str(toml), "--lam", "0.5", "--out", str(out), "--no-progress"]
    )
    assert code == 0
    saved = TrainConfig.from_dict(json.loads((out / "config.json").read_text()))
    assert (saved.lam, saved.seed, saved.episodes) == (
        0.5,
        3,
        5,
    )  # flag over file, file over default
    assert saved.algo_kwargs == {"learning_starts": 50, "buffer_size": 500}
    as_json = tmp_path / "run.json"
    as_json.write_text(json.dumps({**saved.to_dict(), "lam": 0.1}))
    code = main(["train", "--config", str(as_json), "--out", str(tmp_path / "j"), "--no-progress"])
    assert code == 0
    assert json.loads((tmp_path / "j" / "config.json").read_text())["lam"] == 0.1


@pytest.mark.parametrize(
    ("text", "needle"),
    [("lam = 0.2\nbogus = 1\n", "unknown fields"), ("lam = [", "not valid TOML")],
)
def test_a_bad_config_file_is_a_one_line_error(tmp_path, text, needle):
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    result = run_cli("train", "--config", str(bad), "--out", str(tmp_path / "r"))
    assert result.returncode == 2
    assert needle in result.stderr and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def _sweep(config, out, *extra: str) -> int:
    """``sadrl sweep --config CONFIG --out OUT`` on one worker, in this process."""
    return main(
        [
            "sweep",
            "--config",
            str(config),
            "--out",
            str(out),
            "--workers",
            "1",
            "--no-progress",
            *extra,
        ]
    )


def test_sweep_takes_its_grid_from_the_config_file(tmp_path):
    toml = _tiny_toml(tmp_path / "sweep.toml", lams="[0.0, 0.5]", seeds="[1]")
    code = _sweep(toml, tmp_path / "s")
    assert code == 0
    names = sorted(p.name for p in (tmp_path / "s" / "runs").iterdir())
    assert len(names) == 2 and all("seed1" in n for n in names)
    assert any("lam0.5" in n for n in names) and any("lam0__" in n for n in names)


def test_tensorboard_events_are_written_per_run_with_sadrl_scalars(tmp_path):
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    toml = _tiny_toml(tmp_path / "run.toml")
    logs = tmp_path / "tb"
    code = _sweep(toml, tmp_path / "s", "--lams", "0.5", "--tensorboard", str(logs))
    assert code == 0
    (run,) = (tmp_path / "s" / "runs").iterdir()
    folder = logs / run.name
    assert list(folder.glob("events.out.tfevents.*"))
    events = EventAccumulator(str(folder))
    events.Reload()
    tags = set(events.Tags()["scalars"])
    assert {"sadrl/surrogate_accuracy", "sadrl/episode_return", "sadrl/env_return"} <= tags
    assert "sadrl/lam" in tags and "rollout/ep_rew_mean" in tags
    assert all(e.value == 0.5 for e in events.Scalars("sadrl/lam"))


def test_a_sweep_config_seed_is_the_default_seed_and_bad_lists_are_errors(tmp_path):
    toml = _tiny_toml(tmp_path / "s.toml", seed=2, lams="[0.0]")
    code = _sweep(toml, tmp_path / "s")
    assert code == 0
    (run,) = (tmp_path / "s" / "runs").iterdir()
    assert "seed2" in run.name
    bad = _tiny_toml(tmp_path / "b.toml", lams='["a"]')
    result = run_cli("sweep", "--config", str(bad), "--out", str(tmp_path / "b"))
    assert result.returncode == 2 and "lams must be a list of numbers" in result.stderr


def test_reproduce_passes_strict_provenance_through(monkeypatch, tmp_path):
    import sadrl.reproduce as rep
    from sadrl.cli import main

    seen = {}

    def fake(*args, **kwargs):
        seen.update(kwargs)
        return tmp_path / "report.md"

    monkeypatch.setattr(rep, "reproduce", fake)
    argv = ["reproduce", "agw", "--preset", "smoke", "--out", str(tmp_path), "--no-progress"]
    assert main([*argv, "--strict-provenance"]) == 0 and seen["strict_provenance"] is True
    assert main(argv) == 0 and seen["strict_provenance"] is False
