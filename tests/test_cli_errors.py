"""The CLI as a hostile user drives it: each bad input is one line on stderr and exit 2,
and nothing that was there is lost."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import run_main, run_sadrl

from sadrl.cli import main
from sadrl.runtime.evaluation import EVAL_FILE
from sadrl.runtime.storage import read_json

GRID = ["--env", "sadrl/AdversarialGridWorld-v0", "--algo", "dqn"]
TINY = ["--timesteps", "300", "--episodes", "5"]


@pytest.fixture
def run_dir(agw_smoke, tmp_path) -> Path:
    """A copy of one finished, evaluated grid-world run of the smoke reproduction."""
    source = next(p for p in sorted((agw_smoke / "runs").iterdir()) if not p.name.startswith("."))
    return Path(shutil.copytree(source, tmp_path / "copies" / source.name))


def _one_line_error(capsys, argv: list[str]) -> str:
    try:
        code = main(argv)
    except SystemExit as stop:  # argparse's own errors (same one-line format)
        code = stop.code
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sadrl: error:"), err
    assert "Traceback" not in err
    return lines[0]


BAD_TRAIN = [
    (["--algo-kwargs", '{"foo": 1}'], "rejected the algorithm arguments"),
    (["--algo-kwargs", '{"device": "cuda"}'], "device"),
    (["--algo-kwargs", '{"seed": 3}'], "seed"),
    (["--algo-kwargs", '{"learning_rate": "x"}'], "learning_rate"),
    (["--algo-kwargs", '{"gamma": "0.9"}'], "gamma"),
    (["--algo-kwargs", '{"policy_kwargs": {"net_arch": "abc"}}'], "net_arch"),
    (["--algo-kwargs", '{"buffer_size": -1}'], "buffer_size"),
    (["--env-kwargs", '{"max_episode_steps": -3}'], "max_episode_steps"),
    (["--env-kwargs", '{"observer_p": 2}'], "observer_p"),
    (["--horizon", "5"], "shorter than the env's step limit"),
    (["--lam", "2"], "lam must be in"),
    (["--reward", "timed"], "reward must be one of"),
    (["--checkpoint-every", "-2"], "checkpoint_every must be an integer >= 0"),
]


@pytest.mark.parametrize(("extra", "message"), BAD_TRAIN)
def test_bad_train_arguments_fail_before_training(tmp_path, capsys, extra, message):
    out = tmp_path / "run"
    line = _one_line_error(capsys, ["train", *GRID, *TINY, *extra, "--out", str(out)])
    assert message in line
    assert list(tmp_path.iterdir()) == []  # nothing was written


def test_train_defaults_on_an_env_without_outcome_fail_at_once(tmp_path, capsys):
    line = _one_line_error(capsys, ["train", "--out", str(tmp_path / "r"), *TINY])
    assert "task_outcome" in line and "--reward additive" in line
    assert _one_line_error(capsys, ["train", "--env", "NoSuchEnv-v9", "--out", str(tmp_path)])


def test_a_dangling_out_symlink_is_refused_before_training(tmp_path, capsys):
    link = tmp_path / "out"
    link.symlink_to(tmp_path / "nowhere" / "run")
    assert "dangling" in _one_line_error(capsys, ["train", *GRID, *TINY, "--out", str(link)])


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--lams", "0,2"], "lam must be in"),
        (["--lams", ""], "at least one number"),
        (["--lams", "0", "--seeds", ","], "at least one integer"),
        (["--lams", "0", "--workers", "0"], ">= 1"),
        (["--lams", "0", "--workers", "-1"], ">= 1"),
        (["--lams", "0", "--eval-episodes", "-2"], ">= 0"),
    ],
)
def test_bad_sweep_grids_fail_before_any_run(tmp_path, capsys, extra, message):
    out = tmp_path / "sweep"
    assert message in _one_line_error(capsys, ["sweep", *GRID, *TINY, *extra, "--out", str(out)])
    assert not out.exists()


@pytest.mark.parametrize("episodes", ["0", "-1"])
def test_evaluate_refuses_non_positive_counts_and_keeps_the_evaluation(run_dir, capsys, episodes):
    before = (run_dir / EVAL_FILE).read_bytes()
    assert ">= 1" in _one_line_error(capsys, ["evaluate", str(run_dir), "--episodes", episodes])
    assert (run_dir / EVAL_FILE).read_bytes() == before


@pytest.mark.parametrize(
    ("gif", "message"), [("episode.png", "ending in .gif"), ("/no/such/dir/e.gif", "writable")]
)
def test_gif_paths_are_checked_before_playing(run_dir, tmp_path, capsys, gif, message):
    path = gif if gif.startswith("/") else str(tmp_path / gif)
    assert message in _one_line_error(capsys, ["evaluate", str(run_dir), "--gif", path])


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (lambda d: (d / "model.zip").write_bytes(b""), "empty"),
        (lambda d: (d / "model.zip").write_bytes(b"PK\x03\x04 truncated"), "damaged"),
        (lambda d: (d / "config.json").write_text(""), "config.json"),
        (lambda d: (d / "config.json").write_text('{"env": "Nope-v0", "algo": "dqn"}'), "Nope"),
        (lambda d: (d / "config.json").write_text('{"algo": "ppo"}'), "not a ppo model"),
    ],
)
def test_damaged_runs_give_named_errors(run_dir, capsys, damage, message):
    if "ppo" in message:  # a DQN model under a config that says PPO
        data = read_json(run_dir / "config.json")
        (run_dir / "config.json").write_text(json.dumps({**data, "algo": "ppo"}))
    else:
        damage(run_dir)
    assert message in _one_line_error(capsys, ["evaluate", str(run_dir), "--episodes", "2"])


def test_a_truncated_episode_table_is_a_named_error(run_dir, capsys):
    data = (run_dir / EVAL_FILE).read_bytes()
    (run_dir / EVAL_FILE).write_bytes(data[: len(data) // 2])
    line = _one_line_error(capsys, ["analyze", "entropy", str(run_dir.parent)])
    assert "not Parquet" in line
    assert ">= 1" in _one_line_error(
        capsys, ["analyze", "entropy", str(run_dir.parent), "--bootstrap", "0"]
    )


def test_reproduce_refuses_a_folder_that_is_not_a_reproduction(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "report.md").write_text("my own report")
    line = _one_line_error(capsys, ["reproduce", "agw", "--preset", "smoke", "--out", str(out)])
    assert "not a reproduction" in line
    assert (out / "report.md").read_text() == "my own report"
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "reproduce.json").write_text("{")
    assert "reproduce.json" in _one_line_error(capsys, ["report", str(tmp_path / "bad")])


def test_report_refuses_an_incomplete_run_set_unless_allowed(agw_smoke, tmp_path, capsys):
    out = Path(shutil.copytree(agw_smoke, tmp_path / "agw"))
    victim = next(p for p in sorted((out / "runs").iterdir()) if not p.name.startswith("."))
    shutil.rmtree(victim)
    line = _one_line_error(capsys, ["report", str(out)])
    assert "incomplete" in line and victim.name in line
    assert main(["report", str(out), "--allow-incomplete"]) == 0
    assert "incomplete" in capsys.readouterr().out


def test_a_resumed_reproduction_with_another_preset_is_refused_even_after_an_early_kill(
    tmp_path,
):
    out = tmp_path / "agw"
    cmd = [sys.executable, "-m", "sadrl.cli", "reproduce", "agw", "--preset", "smoke"]
    proc = subprocess.Popen([*cmd, "--out", str(out), "--no-progress"], stderr=subprocess.PIPE)
    deadline = time.time() + 60
    while time.time() < deadline and not (out / "reproduce.json").is_file():
        time.sleep(0.05)
    time.sleep(6)  # past one beat of the invocation clock
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    meta = read_json(out / "reproduce.json")
    assert meta["preset"] == "smoke"
    # the killed invocation's time is kept (it ran for about six seconds)
    assert meta["invocations"][0]["seconds"] >= 4 and not meta["invocations"][0]["finished"]
    other = run_sadrl("reproduce", "agw", "--preset", "demo", "--out", str(out))
    assert other.returncode == 2 and "preset smoke" in other.stderr
    assert other.stderr.count("\n") == 1


def test_reported_wall_time_sums_every_invocation_killed_ones_included(agw_smoke, tmp_path):
    from sadrl.runtime.storage import atomic_write_json

    out = Path(shutil.copytree(agw_smoke, tmp_path / "agw"))
    meta = read_json(out / "reproduce.json")
    killed = {"seconds": 600.0, "runs_completed": 0, "finished": False}
    atomic_write_json(
        out / "reproduce.json", {**meta, "invocations": [killed, *meta["invocations"]]}
    )
    assert main(["reproduce", "agw", "--preset", "smoke", "--out", str(out), "--no-progress"]) == 0
    before = len(meta["invocations"])
    meta = read_json(out / "reproduce.json")
    assert len(meta["invocations"]) == before + 2 and meta["invocations"][-1]["finished"]
    total = sum(i["seconds"] for i in meta["invocations"])
    text = (out / "report.md").read_text()
    minutes = float(text.split("Wall time: ")[1].split(" min")[0])
    assert 10.0 <= minutes <= total / 60 + 0.05


def test_a_model_of_another_algorithm_as_init_model_is_refused(run_dir, tmp_path, capsys):
    argv = ["train", "--env", "sadrl/AdversarialGridWorld-v0", "--algo", "ppo", *TINY]
    argv += ["--init-model", str(run_dir / "model.zip"), "--out", str(tmp_path / "r")]
    assert "not a ppo model" in _one_line_error(capsys, argv)


def test_the_horizon_is_the_same_through_every_factory_path():
    from sadrl.training import TrainConfig, make_vec_env

    base = TrainConfig.from_flat(
        env="sadrl/AdversarialGridWorld-v0", algo="dqn", env_kwargs={"max_steps": 50}, n_envs=2
    )
    for vec_env in ("dummy", "native"):
        venv = make_vec_env(base.replace(vec_env=vec_env))
        scorer = venv.scorer if vec_env == "native" else venv.envs[0].scorer
        assert scorer.config.horizon == 50, vec_env
        venv.close()


def test_a_bad_horizon_in_a_config_file_is_one_line_and_exit_2(tmp_path):
    path = tmp_path / "h.toml"
    path.write_text('horizon = "abc"\n', encoding="utf-8")
    result = run_main("train", "--config", str(path), "--out", str(tmp_path / "o"))
    assert result.returncode == 2
    assert "horizon" in result.stderr and "Traceback" not in result.stderr


def test_an_old_experiment_name_still_works_with_a_one_line_note(capsys):
    from sadrl.reproduce import DEPRECATED, canonical, experiment

    for old, new in DEPRECATED.items():
        assert canonical(old) == new and experiment(old) is experiment(new)
    assert main(["reproduce", "beyond", "--preset", "huge", "--out", "x"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0].startswith("sadrl: note: 'beyond' is now 'memory'")
    assert err[1].startswith("sadrl: error: unknown preset")


# --- issue 29: bad input is refused in one line before anything is written -----------

ONE = ["--workers", "1", "--no-progress"]


def _nothing_written(tmp_path: Path, *kept: str) -> None:
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(kept)


@pytest.fixture
def no_gpu(monkeypatch):
    """A torch that sees no CUDA or MPS device, whatever this machine has."""
    import torch

    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 0)
    monkeypatch.setattr(torch.backends.mps, "is_available", lambda: False)


@pytest.mark.parametrize("device", ["cuda", "cuda:1", "mps"])
def test_a_device_torch_cannot_see_is_refused_before_training(tmp_path, capsys, no_gpu, device):
    out = tmp_path / "run"
    line = _one_line_error(capsys, ["train", *GRID, *TINY, "--device", device, "--out", str(out)])
    assert f"device {device!r}" in line and "--device cpu" in line
    out = tmp_path / "sweep"
    argv = ["sweep", *GRID, *TINY, "--lams", "0", "--device", device, *ONE, "--out", str(out)]
    assert f"device {device!r}" in _one_line_error(capsys, argv)
    _nothing_written(tmp_path)


def test_a_cuda_index_past_the_visible_gpus_is_refused(monkeypatch):
    import torch

    from sadrl.errors import InvalidParameterError
    from sadrl.training.config import check_device

    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 2)
    check_device("cuda")
    check_device("cuda:1")
    with pytest.raises(InvalidParameterError, match="2 CUDA device"):
        check_device("cuda:2")
    check_device("cpu")
    check_device("auto")


def test_a_negative_seed_is_refused_from_a_flag_a_config_file_and_a_sweep(tmp_path, capsys):
    out = tmp_path / "run"
    assert "seed" in _one_line_error(
        capsys, ["train", *GRID, *TINY, "--seed", "-1", "--out", str(out)]
    )
    config = tmp_path / "c.toml"
    config.write_text("seed = -1\n", encoding="utf-8")
    argv = ["train", *GRID, *TINY, "--config", str(config), "--out", str(out)]
    assert "seed" in _one_line_error(capsys, argv)
    config.write_text("seed = 1.5\n", encoding="utf-8")
    assert "seed" in _one_line_error(capsys, argv)
    argv = ["sweep", *GRID, *TINY, "--lams", "0", "--seeds", "0,-1", *ONE, "--out", str(out)]
    assert "seed" in _one_line_error(capsys, argv)
    _nothing_written(tmp_path, "c.toml")


def test_a_tensorboard_folder_that_cannot_be_made_is_refused_before_training(tmp_path, capsys):
    (tmp_path / "afile").write_text("not a folder")
    board = str(tmp_path / "afile" / "tb")
    out = tmp_path / "run"
    argv = ["train", *GRID, *TINY, "--tensorboard", board, "--out", str(out)]
    line = _one_line_error(capsys, argv)
    assert "tensorboard" in line and "afile" in line and "AttributeError" not in line
    argv = ["sweep", *GRID, *TINY, "--lams", "0", "--tensorboard", board, *ONE, "--out", str(out)]
    assert "tensorboard" in _one_line_error(capsys, argv)
    _nothing_written(tmp_path, "afile")


@pytest.mark.parametrize(
    ("executor", "known"),
    [
        ("ray", ["address", "max_retries", "num_cpus"]),
        ("slurm", ["partition", "time", "slurm_<name>"]),
    ],
)
def test_unknown_executor_options_are_one_line_listing_the_known_ones(
    tmp_path, capsys, monkeypatch, executor, known
):
    monkeypatch.chdir(tmp_path)  # the slurm executor's log folder would go here
    out = tmp_path / "sweep"
    argv = ["sweep", *GRID, *TINY, "--lams", "0", "--no-progress", "--out", str(out)]
    argv += ["--executor", executor, "--executor-opt", '{"foo": 1, "partitio": "cpu"}']
    line = _one_line_error(capsys, argv)
    assert "'foo'" in line and "'partitio'" in line
    assert all(name in line for name in known), line
    _nothing_written(tmp_path)


SWEEP_REFUSED = [
    (["--env", "NoSuchEnv-v9", "--algo", "dqn"], "unknown environment"),
    ([*GRID, "--surrogate", "nope"], "unknown surrogate"),
    ([*GRID, "--env-kwargs", '{"foo": 1}'], "argument 'foo'"),
    (["--env", "CartPole-v1", "--algo", "dqn", "--reward", "paper"], "task_outcome"),
    ([*GRID, "--horizon", "5"], "shorter than the env's step limit"),
    (["--env", "CartPole-v1", "--algo", "sac", "--reward", "additive"], "Box action space"),
]


@pytest.mark.parametrize(("extra", "message"), SWEEP_REFUSED)
def test_a_sweep_checks_every_config_before_it_writes(tmp_path, capsys, extra, message):
    out = tmp_path / "sweep"
    argv = ["sweep", *extra, *TINY, "--lams", "0,0.5", "--seeds", "0,1", *ONE, "--out", str(out)]
    assert message in _one_line_error(capsys, argv)
    _nothing_written(tmp_path)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--lams", "0,0"], "0.0 twice"),
        (["--lams", "0.5,0,0.50"], "0.5 twice"),
        (["--lams", "0", "--seeds", "0,1,0"], "0 twice"),
    ],
)
def test_a_lam_or_seed_given_twice_is_refused(tmp_path, capsys, extra, message):
    out = tmp_path / "sweep"
    line = _one_line_error(capsys, ["sweep", *GRID, *TINY, *extra, *ONE, "--out", str(out)])
    assert message in line
    config = tmp_path / "grid.toml"
    config.write_text("lams = [0.0, 0.5]\nseeds = [3, 3]\n", encoding="utf-8")
    argv = ["sweep", *GRID, *TINY, "--config", str(config), *ONE, "--out", str(out)]
    assert "3 twice" in _one_line_error(capsys, argv)
    _nothing_written(tmp_path, "grid.toml")


def test_run_sweep_refuses_the_same_run_twice(tmp_path):
    from sadrl.errors import InvalidParameterError
    from sadrl.runtime.sweep import run_sweep
    from sadrl.training import TrainConfig

    config = TrainConfig.from_flat(env="sadrl/AdversarialGridWorld-v0", algo="dqn", lam=0.0)
    with pytest.raises(InvalidParameterError, match=r"1 run\(s\) more than once"):
        run_sweep([config, config.replace(lam=0.5), config], tmp_path / "s", workers=1)
    assert not (tmp_path / "s").exists()


@pytest.fixture(scope="module")
def tiny_runs(tmp_path_factory) -> Path:
    """Two finished tiny grid-world runs (a few seconds), copied by the tests that damage one."""
    from sadrl.training import TrainConfig, train

    root = tmp_path_factory.mktemp("tiny")
    for seed in (0, 1):
        config = TrainConfig.from_flat(
            env="sadrl/AdversarialGridWorld-v0", algo="dqn", timesteps=300, episodes=3, seed=seed
        )
        train(config, root / f"seed{seed}")
    return root


@pytest.mark.parametrize(
    "damage",
    [
        lambda d: (d / "model.zip").write_bytes(b""),
        lambda d: (d / "config.json").write_text('{"env": "Nope-v0", "algo": "dqn"}'),
        lambda d: shutil.rmtree(d),  # a folder that holds no run at all
    ],
)
@pytest.mark.parametrize("adversaries", [False, True])
def test_evaluate_checks_every_run_before_it_writes_any(
    tiny_runs, tmp_path, capsys, damage, adversaries
):
    good, bad = (Path(shutil.copytree(tiny_runs / s, tmp_path / s)) for s in ("seed0", "seed1"))
    damage(bad)
    argv = ["evaluate", str(good), str(bad), "--episodes", "2"]  # the suite needs 2
    _one_line_error(capsys, [*argv, "--adversaries"] if adversaries else argv)
    assert not (good / EVAL_FILE).exists() and not (good / "adversaries.csv").exists()
