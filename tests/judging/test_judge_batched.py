"""The judge's batched plays: a deterministic policy's play on the env's batched form is
its single-env play, episode for episode; where the batched form would not replay the
env, the judge plays one episode at a time."""

from __future__ import annotations

import sys

import gymnasium as gym
import pytest
from stable_baselines3 import PPO

import sadrl  # noqa: F401
from sadrl.judging import judge
from sadrl.judging.batched import batched_form


def _sequential(monkeypatch):
    monkeypatch.setattr(sys.modules["sadrl.judging.play"], "batched_form", lambda env: None)


def _same_mode_play(monkeypatch, env_id, kwargs):
    model = PPO("MlpPolicy", gym.make(env_id, **kwargs), seed=0, n_steps=64)
    fast = judge(model, gym.make(env_id, **kwargs), episodes=12, exploiter=False)
    _sequential(monkeypatch)
    slow = judge(model, gym.make(env_id, **kwargs), episodes=12, exploiter=False)
    a, b = fast.to_dict()["mode"], slow.to_dict()["mode"]
    # the batched env's rewards are float32 (SB3's VecEnv): SaM's fractional returns
    # agree to float32 precision, everything else exactly
    assert a.pop("return") == pytest.approx(b.pop("return"), rel=1e-6)
    ra, rb = a["intervals"].pop("return"), b["intervals"].pop("return")
    assert ra == pytest.approx(rb, rel=1e-6)
    assert a == b


def test_a_deterministic_play_is_the_same_batched_or_one_episode_at_a_time(monkeypatch):
    _same_mode_play(monkeypatch, "sadrl/DecoyGridWorld-v0", {"decoys": 2})


def test_a_deterministic_sam_play_is_the_same_batched_or_one_episode_at_a_time(monkeypatch):
    _same_mode_play(monkeypatch, "sadrl/SharksAndMinnows-v0", {})


def test_envs_the_batched_form_would_not_replay_are_played_one_episode_at_a_time():
    assert batched_form(gym.make("sadrl/DecoyGridWorld-v0")) is not None
    assert batched_form(gym.make("CartPole-v1")) is None  # no batched form
    wrapped = gym.wrappers.TransformReward(gym.make("sadrl/DecoyGridWorld-v0"), lambda r: 2 * r)
    assert batched_form(wrapped) is None  # a wrapper of the user's
    assert batched_form(gym.make("sadrl/AdversarialGridWorld-v0", max_episode_steps=50)) is None
    from sadrl.adversaries import make_opponent

    env_id = "sadrl/AdversarialGridWorld-v0"
    learning = gym.make(env_id, observer_rule="surrogate", opponent=make_opponent(env_id))
    assert batched_form(learning) is None  # a learning observer shares what it learns
