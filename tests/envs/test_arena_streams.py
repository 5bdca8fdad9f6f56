"""The batched VecEnvs' array generators (ArenaStreams) and the kernels' draws replay
numpy's Generator calls bit for bit, and the VecEnvs' fast paths give what the direct
forms give."""

from __future__ import annotations

import math

import numpy as np
import pytest
from grid_rules import observation, predict_action
from gymnasium.error import Error as GymError
from gymnasium.utils.seeding import np_random
from numba import njit

from sadrl.envs.grid_dynamics import (
    GridBatch,
    GridParams,
    batch_observation,
    batch_predict_action,
)
from sadrl.envs.grid_world_vec import AdversarialGridWorldVecEnv
from sadrl.envs.jit_random import draw_bounded, draw_double, generator_rng, stream_rng
from sadrl.envs.sam_dynamics import (
    SamParams,
    SamState,
    draw_arenas,
    observe,
    reset_state,
    wrap_angle,
)
from sadrl.envs.sharks_minnows_vec import SharksAndMinnowsVecEnv
from sadrl.envs.streams import ArenaStreams, Draws
from sadrl.errors import InvalidParameterError

SEEDS = [0, 1, 7, 2**32 - 1, 2**32, 2**63 + 5, 2**64 - 1, 2**64, 2**100 + 3, 2**128 - 1]
SEEDS += [2**128, 2**140 + 7, 123456789]
#: bounds for integers(n): no draw, small, powers of two, and near 2**32, where numpy's
#: Lemire method rejects often (3 * 2**30 rejects a quarter of the draws)
HIGHS = [1, 2, 3, 4, 7, 8, 10, 100, 2**16, 2**31, 2**31 + 1, 3 * 2**30, 2**32 - 5, 2**32 - 1]
HIGHS += [2**32]


def _same_state(streams: ArenaStreams, gens: list[np.random.Generator]) -> None:
    for i, gen in enumerate(gens):
        assert streams.generator(i).bit_generator.state == gen.bit_generator.state, i


def test_seeding_equals_np_random() -> None:
    streams = ArenaStreams(len(SEEDS))
    streams.seed(np.arange(len(SEEDS)), SEEDS)
    _same_state(streams, [np_random(s)[0] for s in SEEDS])


@pytest.mark.parametrize("trial", range(4))
def test_draws_equal_generator_calls_on_random_sequences(trial: int) -> None:
    rng = np.random.default_rng(trial)
    n = len(SEEDS)
    streams = ArenaStreams(n)
    streams.seed(np.arange(n), SEEDS)
    gens = [np_random(s)[0] for s in SEEDS]
    for _ in range(600):
        rows = rng.permutation(n)[: rng.integers(1, n + 1)]  # distinct, any order
        if rng.random() < 0.35:
            got = streams.uniform(rows)
            want = np.array([gens[i].random() for i in rows])
        else:
            highs = rng.choice(HIGHS, size=len(rows))
            got = streams.integers(rows, highs)
            want = np.array([gens[i].integers(h) for i, h in zip(rows, highs, strict=True)])
        np.testing.assert_array_equal(got, want)
        assert got.dtype == want.dtype
    _same_state(streams, gens)


@pytest.mark.parametrize("count", [1, 2, 3])
def test_uniforms_equal_successive_random_calls(count: int) -> None:
    streams = ArenaStreams(len(SEEDS))
    streams.seed(np.arange(len(SEEDS)), SEEDS)
    gens, again = ([np_random(s)[0] for s in SEEDS] for _ in range(2))
    streams.integers(np.arange(len(SEEDS)), np.full(len(SEEDS), 10))  # a buffered half stays
    for g in gens + again:
        g.integers(10)
    rows = np.array([5, 0, 12, 3])
    want = np.array([[gens[i].random() for i in rows] for _ in range(count)])
    np.testing.assert_array_equal(streams.uniforms(rows, count), want)
    _same_state(streams, gens)
    np.testing.assert_array_equal(Draws(again).uniforms(rows, count), want)


def test_a_handed_on_generator_continues_the_stream() -> None:
    streams = ArenaStreams(3)
    streams.seed(np.arange(3), [5, 6, 7])
    streams.integers(np.arange(3), np.array([10, 10, 10]))  # leaves a buffered half
    gen = streams.generator(1)
    assert gen.integers(1000) == streams.integers(np.array([1]), np.array([1000]))[0]
    assert gen.random() == streams.uniform(np.array([1]))[0]


def test_entropy_seeding_gives_distinct_streams() -> None:
    streams = ArenaStreams(64)
    streams.seed_from_entropy(np.arange(64))
    assert len(set(streams.uniform(np.arange(64)).tolist())) == 64


def test_bad_seeds_and_bounds_are_refused() -> None:
    streams = ArenaStreams(2)
    with pytest.raises(GymError):
        streams.seed(np.arange(1), [-1])
    with pytest.raises(InvalidParameterError):
        streams.integers(np.arange(1), np.array([0]))
    with pytest.raises(InvalidParameterError):
        streams.integers(np.arange(1), np.array([2**32 + 1]))


def test_grid_vecenv_of_2048_arenas_equals_a_copy_with_direct_draws() -> None:
    n = 2048
    fast = AdversarialGridWorldVecEnv(n, seed=3)
    direct = AdversarialGridWorldVecEnv(n, seed=3)
    obs = fast.reset()
    np.testing.assert_array_equal(obs, direct.reset())
    direct._draws = Draws([direct._draws.generator(i) for i in range(n)])
    actions = np.random.default_rng(4).integers(0, 4, (40, n))
    for a in actions:
        got, want = fast.step(a), direct.step(a)
        for g, w in zip(got[:3], want[:3], strict=True):
            np.testing.assert_array_equal(g, w)
        for gi, wi in zip(got[3], want[3], strict=True):
            assert gi.keys() == wi.keys()
            if "terminal_observation" in gi:
                np.testing.assert_array_equal(
                    gi["terminal_observation"], wi["terminal_observation"]
                )
    np.testing.assert_array_equal(fast._batch.blocked, direct._batch.blocked)


def test_sam_vecenv_of_2048_arenas_equals_a_copy_with_direct_draws() -> None:
    n = 2048
    fast = SharksAndMinnowsVecEnv(n, seed=8)
    gens = [np_random(8 + i)[0] for i in range(n)]
    np.testing.assert_array_equal(fast.reset(), _observed(reset_state(gens, n, fast.params)))
    direct = SharksAndMinnowsVecEnv(n, seed=8)
    direct.reset()
    direct._draws = Draws([direct._draws.generator(i) for i in range(n)])
    rng = np.random.default_rng(9)
    done = 0
    for _ in range(120):
        a = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        got, want = fast.step(a), direct.step(a)
        for g, w in zip(got[:3], want[:3], strict=True):
            np.testing.assert_array_equal(g, w)
        done += int(got[2].sum())
    assert done > 0  # some arenas were reset, so resets drew from the streams


def _observed(state: SamState) -> np.ndarray:
    return observe(state, SamParams())


def test_draw_arenas_equals_reset_state() -> None:
    params = SamParams(arena_height=37.0, spawn_margin=2.5)
    streams = ArenaStreams(50)
    streams.seed(np.arange(50), range(50))
    got = draw_arenas(streams, np.arange(50), params)
    want = reset_state([np_random(s)[0] for s in range(50)], 50, params)
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g, w)


def test_wrap_angle_equals_numpys_remainder() -> None:
    b = 2 * math.pi
    edges = np.array([0.0, -0.0, math.pi, -math.pi, b, -b, 2 * b, -2 * b, 3 * b, 3 * math.pi])
    edges = np.concatenate([edges, edges - math.pi])
    rng = np.random.default_rng(0)
    x = np.concatenate(
        [
            edges,
            np.nextafter(edges, np.inf),
            np.nextafter(edges, -np.inf),
            [np.inf, -np.inf, np.nan, 1e300, -1e300, 5e-324, -5e-324],
            rng.uniform(-20.0, 20.0, 200_000),
            rng.uniform(-1e6, 1e6, 20_000),
        ]
    )
    with np.errstate(invalid="ignore"):
        want = np.remainder(x + math.pi, b) - math.pi
        got = wrap_angle(x)
    same = (got.view(np.uint64) == want.view(np.uint64)) | (np.isnan(got) & np.isnan(want))
    assert same.all(), x[~same][:5]


@pytest.mark.parametrize("window", [1, 3, 8, 47, 48, 60])
def test_prediction_equals_predict_action_for_any_window(window: int) -> None:
    rng = np.random.default_rng(window)
    history = rng.integers(0, 4, (300, 100)).astype(np.int8)
    lengths = rng.integers(1, 100, 300)
    got = batch_predict_action(history, lengths, window)
    for i in range(300):
        assert got[i] == predict_action(history[i, : lengths[i]].tolist(), window)


@pytest.mark.parametrize(
    "kwargs",
    [{"width": 6, "height": 5, "min_goal_distance": 5, "max_steps": 37}, {"observe_time": False}],
)
def test_tabulated_features_equal_the_rules(kwargs: dict) -> None:
    params = GridParams(**kwargs)
    rng = np.random.default_rng(5)
    n, w, h = 300, params.width, params.height
    b = GridBatch(n, params)
    b.nav = np.stack([rng.integers(0, w, n), rng.integers(0, h, n)], axis=1)
    b.goal = np.stack([rng.integers(0, w, n), rng.integers(0, h, n)], axis=1)
    b.obstacles = rng.random((n, h, w)) < 0.3
    b.steps = rng.integers(0, params.max_steps + 1, n)
    obs = batch_observation(b, params)
    rows = rng.permutation(n)[:40]
    np.testing.assert_array_equal(batch_observation(b, params, rows), obs[rows])
    for i in range(n):
        cells = {(int(x), int(y)) for y, x in zip(*np.nonzero(b.obstacles[i]), strict=True)}
        want = observation(tuple(b.nav[i]), tuple(b.goal[i]), cells, int(b.steps[i]), params)
        np.testing.assert_array_equal(obs[i], want)


@njit
def _kernel_draws(rng, n, highs, rounds, out):
    k = 0
    for j in range(rounds):
        for i in range(n):
            out[k] = draw_double(rng, i)
            out[k + 1] = draw_bounded(rng, i, highs[(i + j) % len(highs)])
            k += 2


@pytest.mark.parametrize("form", ["generators", "streams"])
def test_kernel_draws_are_numpys_generator_calls(form: str) -> None:
    """Inside a compiled kernel, ``draw_double``/``draw_bounded`` are ``random()`` and
    ``integers(n)`` bit for bit, and leave every generator (its 32-bit buffer included)
    where those calls would, in both forms (numpy Generators, ArenaStreams' arrays)."""
    seeds, rounds = SEEDS[:8], 300
    highs = np.array(HIGHS, dtype=np.int64)
    want_gens = [np_random(s)[0] for s in seeds]
    want = []
    for j in range(rounds):
        for i, gen in enumerate(want_gens):
            want += [gen.random(), float(gen.integers(highs[(i + j) % len(highs)]))]
    got = np.empty(len(want))
    if form == "generators":
        gens = [np_random(s)[0] for s in seeds]
        _kernel_draws(generator_rng(gens), len(seeds), highs, rounds, got)
        assert [g.bit_generator.state for g in gens] == [g.bit_generator.state for g in want_gens]
    else:
        streams = ArenaStreams(len(seeds))
        streams.seed(np.arange(len(seeds)), seeds)
        _kernel_draws(stream_rng(streams), len(seeds), highs, rounds, got)
        _same_state(streams, want_gens)
    np.testing.assert_array_equal(got, np.array(want))


def test_single_grid_env_follows_a_replaced_generator() -> None:
    """The single env's one-call step draws from ``np_random`` as it is now: replaced
    mid-episode, the new generator is the one that advances (as the general step does)."""
    import gymnasium as gym

    runs = []
    for fast in (True, False):
        env = gym.make("sadrl/AdversarialGridWorld-v0", observer_p=1.0).unwrapped
        env.reset(seed=3)
        trace = []
        for t in range(30):
            if t == 10:
                env.np_random = np.random.default_rng(11)
            action = t % 4 if fast else np.array(t % 4)  # a 0-d array takes the general step
            obs, r, te, tr, _ = env.step(action)
            trace.append((obs.tobytes(), r, te, tr))
            if te or tr:
                break
        runs.append((trace, env.np_random.bit_generator.state))
    assert runs[0] == runs[1]


@pytest.mark.parametrize("copy_how", ["pickle", "deepcopy"])
def test_a_copied_single_grid_env_draws_from_its_own_generator(copy_how: str) -> None:
    """The one-call step holds its generator's raw addresses; a pickled or deep-copied
    env rebuilds them for its own generator (a checkpoint's resume), so the copy plays on
    as the original does and leaves the original's generator alone."""
    import copy
    import pickle

    import gymnasium as gym

    def play(e: gym.Env, steps: int) -> list[bytes]:
        seen = []
        for t in range(steps):
            obs, _, te, tr, _ = e.step(t % 4)
            seen.append(obs.tobytes())
            if te or tr:
                seen.append(e.reset()[0].tobytes())
        return seen

    env = gym.make("sadrl/AdversarialGridWorld-v0", observer_p=0.5).unwrapped
    env.reset(seed=4)
    play(env, 3)  # the one-call path is set up and taken
    twin = pickle.loads(pickle.dumps(env)) if copy_how == "pickle" else copy.deepcopy(env)
    before = env.np_random.bit_generator.state
    got = play(twin, 200)
    assert env.np_random.bit_generator.state == before  # the copy drew from its own
    assert got == play(env, 200)
    assert twin.np_random.bit_generator.state == env.np_random.bit_generator.state
