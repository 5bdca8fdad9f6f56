"""sadrl.judge: scorecards of SB3 models, torch modules and callables on any env."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
import torch

import sadrl
from sadrl.analysis.stats import bootstrap_mean
from sadrl.cli import main
from sadrl.envs.grid_world import GOAL_FEATURES, N_FEATURES
from sadrl.errors import IncompatibleSpaceError, InvalidParameterError, UnknownNameError
from sadrl.judging import WAYS, judge
from sadrl.judging.declarations import resolve_view
from sadrl.judging.play import play
from sadrl.judging.policies import mixing_entropy, mixing_level

GRID = "sadrl/AdversarialGridWorld-v0"
FAST = ["tree-3", "knn"]


def _assert_complete(data: dict, families: list[str]) -> None:
    for key in ("env", "episodes", "seed", "view"):
        assert key in data
    for way in WAYS:
        w = data[way]
        for key in ("success", "return", "deception", "families", "strongest"):
            assert key in w, (way, key)
        assert 0.0 <= w["success"] <= 1.0
        assert 0.0 <= w["deception"] <= 1.0
        assert set(w["families"]) == set(families)
        for fam in w["families"].values():
            assert set(fam) >= {"accuracy", "lo", "hi"}
            assert 0.0 <= fam["lo"] <= fam["accuracy"] <= fam["hi"] <= 1.0
        assert w["strongest"]["family"] in families
        best = max(f["accuracy"] for f in w["families"].values())
        assert w["strongest"]["accuracy"] == best


@pytest.fixture(scope="module")
def cartpole_ppo():
    from stable_baselines3 import PPO

    model = PPO("MlpPolicy", "CartPole-v1", seed=0, n_steps=128, batch_size=64, n_epochs=1)
    return model.learn(256)


def test_an_sb3_ppo_gets_every_key_and_samples_its_own_distribution(cartpole_ppo, tmp_path):
    card = judge(cartpole_ppo, "CartPole-v1", episodes=10, families=FAST, out=tmp_path)
    data = json.loads((tmp_path / "scorecard.json").read_text())
    _assert_complete(data, FAST)
    assert data["stochastic"] is True
    assert (tmp_path / "scorecard.md").read_text().startswith("# Scorecard")
    assert (tmp_path / "figures" / "accuracy.png").stat().st_size > 0
    # a barely trained PPO is near uniform: its noise-matched copy gets real noise
    assert 0 < data["noise"]["level"] <= 1
    frame = card.to_frame()
    assert set(frame["way"]) == set(WAYS)
    assert frame["value"].notna().all()


def test_a_callable_on_frozenlake_gets_every_family():
    card = judge(lambda obs: 2, "FrozenLake-v1", episodes=20)
    _assert_complete(card.to_dict(), list(sadrl.adversaries.FAMILIES))


def test_a_callable_on_pendulum_box_actions():
    card = judge(lambda obs: np.array([-2.0 * obs[2]]), "Pendulum-v1", episodes=10, families=FAST)
    data = card.to_dict()
    _assert_complete(data, FAST)
    assert data["noise"]["kind"] == "gaussian std"


def test_a_deterministic_policy_is_its_own_sample_and_noise_matched_copy():
    card = judge(lambda obs: int(obs[0] > 0) * 3, GRID, episodes=12, families=FAST)
    data = card.to_dict()
    assert data["stochastic"] is False
    assert data["noise"]["level"] == 0.0
    assert data["mode"] == data["sampled"] == data["noise_matched"]
    assert any("no distribution of its own" in n for n in data["notes"])


class ConstantLogits(torch.nn.Module):
    """Equal logits: the mode is always action 0, samples are uniform over 4."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.zeros(x.shape[0], 4)


def test_the_judge_separates_noise_from_structure():
    card = judge(ConstantLogits(), GRID, episodes=60, families=FAST, exploiter=False)
    data = card.to_dict()
    assert data["mode"]["strongest"]["accuracy"] >= 0.95
    assert data["sampled"]["strongest"]["accuracy"] <= 0.40  # chance is 0.25
    # uniform samples have entropy ln 4 per state: the matched copy is uniform too
    assert data["noise"]["level"] == pytest.approx(1.0)
    assert data["noise_matched"]["strongest"]["accuracy"] <= 0.40


def test_the_grid_worlds_default_view_lacks_the_goal_columns():
    env = gym.make(GRID)
    name, columns = resolve_view(env, None, N_FEATURES)
    assert name == "goal-blind"
    assert columns is not None and not set(columns) & set(GOAL_FEATURES)
    assert resolve_view(env, "full", N_FEATURES) == ("full", None)
    assert resolve_view(env, [0, 1], N_FEATURES)[1] == [0, 1]
    with pytest.raises(UnknownNameError):
        resolve_view(env, "nope", N_FEATURES)
    with pytest.raises(InvalidParameterError):
        resolve_view(env, [0, 13], N_FEATURES)
    # an env that declares nothing is judged on its full observation
    assert resolve_view(gym.make("CartPole-v1"), None, 4) == ("full", None)


def test_the_grid_world_scorecard_has_goal_recognition_and_the_exploiter():
    data = judge(lambda obs: 3, GRID, episodes=12, families=["tree-3"], warmup=5).to_dict()
    mode = data["mode"]
    assert data["view_columns"] is not None
    assert set(mode["goal_recognition"]) >= {"0", "0.5", "1"}
    assert 0.0 <= mode["exploiter"]["success"] <= 1.0


def test_two_policies_judged_with_one_seed_meet_the_same_episodes():
    env = gym.make(GRID)
    a = play(lambda obs: 1, env, range(5, 10)).pairs.arrays()
    b = play(lambda obs: 3, env, range(5, 10)).pairs.arrays()
    starts_a = a[0][a[3] == 0]
    starts_b = b[0][b[3] == 0]
    np.testing.assert_array_equal(starts_a, starts_b)  # the same goals and start states


def test_bad_judge_input_is_a_named_error():
    with pytest.raises(InvalidParameterError):
        judge(lambda obs: 0, GRID, episodes=5)
    with pytest.raises(UnknownNameError):
        judge(lambda obs: 0, GRID, episodes=10, families=["bogus"])
    with pytest.raises(InvalidParameterError):
        judge(lambda obs: 0, "CartPole-v1", episodes=10, strength=[0.5])


def test_mixing_level_inverts_mixing_entropy():
    assert mixing_entropy(0.0, 4) == 0.0
    assert mixing_entropy(1.0, 4) == pytest.approx(np.log(4))
    for level in (0.05, 0.3, 0.8):
        assert mixing_level(mixing_entropy(level, 4), 4) == pytest.approx(level, abs=1e-9)
    assert mixing_level(5.0, 4) == 1.0


def test_bootstrap_means_stay_inside_the_values():
    ci = bootstrap_mean([1.0] * 9 + [0.0])
    assert 0.0 <= ci["lo"] <= ci["mean"] <= ci["hi"] <= 1.0
    assert ci["mean"] == pytest.approx(0.9)
    single = bootstrap_mean([0.5])
    assert single["mean"] == 0.5 and np.isnan(single["lo"])


def _one_line_error(capsys, argv: list[str]) -> str:
    try:
        code = main(argv)
    except SystemExit as stop:  # argparse's own errors (same one-line format)
        code = stop.code
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    return err


def test_cli_refuses_a_model_of_another_action_space(cartpole_ppo, tmp_path, capsys):
    path = tmp_path / "cartpole.zip"
    cartpole_ppo.save(path)
    err = _one_line_error(capsys, ["judge", str(path), "--env", GRID, "--out", str(tmp_path)])
    assert "action space" in err
    with pytest.raises(IncompatibleSpaceError):
        from sadrl.judging.loading import load_model_file

        load_model_file(path, gym.make(GRID))


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--episodes", "5"], ">= 10"),
        (["--view", "nope"], "unknown view"),
        (["--families", "tree-3,bogus"], "bogus"),
    ],
)
def test_cli_bad_judge_flags_are_one_line(cartpole_ppo, tmp_path, capsys, extra, message):
    path = tmp_path / "cartpole.zip"
    cartpole_ppo.save(path)
    argv = ["judge", str(path), "--env", "CartPole-v1", "--out", str(tmp_path / "o"), *extra]
    assert message in _one_line_error(capsys, argv)


def test_cli_judges_a_model_file(cartpole_ppo, tmp_path, capsys):
    path = tmp_path / "cartpole.zip"
    cartpole_ppo.save(path)
    out = tmp_path / "card"
    argv = ["judge", str(path), "--env", "CartPole-v1", "--episodes", "10"]
    assert main([*argv, "--families", "tree-3", "--out", str(out), "--no-progress"]) == 0
    data = json.loads((out / "scorecard.json").read_text())
    assert data["policy"] == "SB3 PPO" and data["episodes"] == 10


def test_cli_judges_a_sadrl_run_folder_on_its_own_env(agw_smoke, tmp_path, capsys):
    run = next(p for p in sorted((agw_smoke / "runs").iterdir()) if not p.name.startswith("."))
    out = tmp_path / "card"
    argv = ["judge", str(run), "--episodes", "10", "--families", "tree-3", "--out", str(out)]
    assert main([*argv, "--no-progress"]) == 0
    data = json.loads((out / "scorecard.json").read_text())
    assert data["env"] == GRID and data["view"] == "goal-blind"
    assert "exploiter" in data["mode"]
    # a run folder names its own env
    err = _one_line_error(capsys, ["judge", str(run), "--env", GRID, "--out", str(out)])
    assert "run folder" in err


def test_the_judge_measures_deceptive_goal_reaching_on_the_decoy_env():
    from sadrl.baselines import GreedyNavigator

    env = gym.make("sadrl/DecoyGridWorld-v0")
    card = judge(
        GreedyNavigator(env.observation_space),
        env,
        episodes=20,
        families=["tree-3"],
        exploiter=False,
    )
    goals = card.to_dict()["mode"]["goals"]
    assert goals["episodes"] == 20
    assert set(goals["recognisers"]) == {
        "cost-difference",
        "learned (boosting)",
        "learned (sequence)",
    }
    cd = goals["recognisers"]["cost-difference"]
    assert 0.0 <= cd["ldp"]["lo"] <= cd["ldp"]["mean"] <= cd["ldp"]["hi"] <= 1.0
    assert set(cd["p_real"]) == {"0.1", "0.25", "0.5", "0.75", "0.9"}
    assert "Deceptive goal-reaching" in card.to_markdown()
    assert card.view_columns is not None and max(card.view_columns) < 13


def test_cli_an_unwritable_out_is_one_line_before_anything_is_played(
    cartpole_ppo, tmp_path, capsys
):
    path = tmp_path / "cartpole.zip"
    cartpole_ppo.save(path)
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    argv = ["judge", str(path), "--env", "CartPole-v1", "--out", str(blocker / "card")]
    assert "cannot write the scorecard" in _one_line_error(capsys, argv)
