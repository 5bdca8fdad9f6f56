"""The fast tree paths grow scikit-learn's tree exactly: same nodes, same predictions.

Both paths are checked in every case: scikit-learn's builder driven directly
(:func:`fast_tree.grow`) and the compiled port (:mod:`sadrl.compiled_tree`), wherever it
grows the case.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import gymnasium as gym
import numpy as np
import pytest
from sklearn.base import clone, is_classifier
from sklearn.tree import DecisionTreeClassifier, DecisionTreeRegressor

import sadrl  # noqa: F401  (registers the envs)
from sadrl import compiled_tree, fast_tree
from sadrl.deception import surrogate_accuracy
from sadrl.errors import InvalidParameterError
from sadrl.surrogates import PRESETS, fit_predict, fit_score
from sadrl.wrappers import SurrogateDeception

pytestmark = pytest.mark.skipif(
    not fast_tree.enabled(), reason="fast tree path not verified for this scikit-learn"
)

TREE = PRESETS["tree"][1](True)
REGRESSION_TREE = PRESETS["regression-tree"][1](False)


@pytest.fixture(autouse=True)
def _default_switch():
    yield
    fast_tree.set_enabled(None)
    fast_tree.set_compiled(None)


def _reference(template, x, y, seed):
    return clone(template).set_params(random_state=seed).fit(x, y)


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def _probes(x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The training points, points between and beyond them, and exact copies of values."""
    jitter = x + rng.normal(0, 0.05, x.shape)
    mixed = x[rng.integers(0, len(x), len(x))].copy()
    cols = rng.integers(0, x.shape[1], len(x))
    mixed[np.arange(len(x)), cols] = x[rng.integers(0, len(x), len(x)), cols]
    return np.ascontiguousarray(np.concatenate([x, jitter, mixed, x * 1.5]), dtype=np.float32)


def assert_exact(template, x, y, seed: int, rng: np.random.Generator) -> None:
    """The fast tree equals the estimator's: every node array and every prediction."""
    x32 = np.ascontiguousarray(x, dtype=np.float32)
    grown = fast_tree.grow(template, x32, y, seed)
    assert grown is not None
    ref = _reference(template, x32, y, seed)
    ours, theirs = grown.tree, ref.tree_
    assert ours.node_count == theirs.node_count
    for name in ("children_left", "children_right", "feature", "threshold", "value"):
        assert _same_bits(getattr(ours, name), getattr(theirs, name)), name
    for name in ("impurity", "n_node_samples", "weighted_n_node_samples"):
        assert _same_bits(getattr(ours, name), getattr(theirs, name)), name
    probes = _probes(x32, rng)
    assert _same_bits(grown.predict(probes), ref.predict(probes))
    fast = fast_tree.tree_fit_predict(template, x32, y, probes, seed)
    assert fast is not None and _same_bits(fast, ref.predict(probes))
    assert_compiled_exact(template, x32, y, seed, probes, ref)
    assert_scored_exact(template, x, y, seed, rng)


def _ported(template) -> bool:
    return template.criterion in compiled_tree.CRITERIA and template.min_weight_fraction_leaf == 0


def assert_compiled_exact(template, x32, y, seed: int, probes, ref) -> None:
    """The compiled builder's nodes and predictions are the estimator's, where it applies."""
    got = fast_tree.compiled_fit_predict(template, x32, y, probes, seed, nodes=True)
    if not _ported(template):
        assert got is None
        return
    assert got is not None
    predicted, nodes = got
    assert _same_bits(predicted, ref.predict(probes))
    theirs = ref.tree_
    assert len(nodes.feature) == theirs.node_count
    for name in ("children_left", "children_right", "feature"):
        assert np.array_equal(getattr(nodes, name), getattr(theirs, name)), name
    for name in ("threshold", "value"):
        assert _same_bits(getattr(nodes, name), getattr(theirs, name)), name


def assert_scored_exact(template, x, y, seed: int, rng: np.random.Generator) -> None:
    """One compiled call (split, fit, predict, count) gives the accuracy the estimator's
    predictions give, for a random split and tolerance, where the compiled builder applies."""
    n = len(x)
    if n < 2:
        return
    discrete = is_classifier(template)
    x64 = np.ascontiguousarray(x, dtype=np.float64)
    y = np.ascontiguousarray(y, dtype=np.int64 if discrete else np.float64)
    perm, n_val = rng.permutation(n), int(rng.integers(1, n))
    epsilon = float(rng.choice([0.0, 0.1, 0.5]))
    hits = fit_score(template, x64, y, perm, n_val, seed=seed, discrete=discrete, epsilon=epsilon)
    if not _ported(template):
        assert hits is None
        return
    assert hits is not None
    train, val = np.sort(perm[n_val:]), np.sort(perm[:n_val])
    fast_tree.set_enabled(False)  # the estimator itself
    try:
        predicted = fit_predict(template, x64[train], y[train], x64[val], seed=seed)
    finally:
        fast_tree.set_enabled(None)
    expected = surrogate_accuracy(predicted, y[val], discrete=discrete, epsilon=epsilon)
    assert hits / n_val == expected


def _templates(classifier: bool):
    if classifier:
        return [
            TREE,
            DecisionTreeClassifier(max_depth=5, criterion="gini"),
            DecisionTreeClassifier(criterion="log_loss", min_samples_leaf=3),
            DecisionTreeClassifier(max_depth=4, max_features="sqrt", min_samples_split=0.2),
        ]
    return [
        REGRESSION_TREE,
        DecisionTreeRegressor(max_depth=3, min_samples_leaf=0.05),
        DecisionTreeRegressor(criterion="absolute_error", max_depth=5),
        DecisionTreeRegressor(max_features=0.5, min_weight_fraction_leaf=0.02),
    ]


@pytest.mark.parametrize("case", range(40))
def test_random_classification_data(case):
    rng = np.random.default_rng(case)
    n = int(rng.integers(2, 400))
    f = int(rng.integers(1, 14))
    x = rng.normal(size=(n, f))
    if case % 3 == 0:  # grid-like features: many ties and constant sub-columns
        x = np.round(x * 2) / 2
    y = rng.integers(0, int(rng.integers(1, 9)), n)
    for template in _templates(True):
        assert_exact(template, x, y, int(rng.integers(2**31 - 1)), rng)


@pytest.mark.parametrize("case", range(40))
def test_random_regression_data(case):
    rng = np.random.default_rng(1000 + case)
    n = int(rng.integers(2, 400))
    f = int(rng.integers(1, 14))
    x = rng.normal(size=(n, f))
    outputs = 1 + case % 3
    y = np.clip(rng.normal(size=(n, outputs)), -1, 1).astype(np.float32).astype(np.float64)
    if outputs == 1 and case % 2:
        y = y[:, 0]
    for template in _templates(False):
        assert_exact(template, x, y, int(rng.integers(2**31 - 1)), rng)


def _adversarial(rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    """Small data sets where tie-breaking, constants and degenerate sizes matter."""
    cases = []
    x = rng.integers(0, 3, (30, 6)).astype(float)  # ties in values and improvements
    cases.append((x, rng.integers(0, 2, 30)))
    dup = np.repeat(rng.normal(size=(5, 4)), 4, axis=0)  # duplicated rows, other labels
    cases.append((dup, rng.integers(0, 3, 20)))
    const = np.hstack([np.ones((25, 3)), rng.normal(size=(25, 2)), np.zeros((25, 4))])
    cases.append((const, rng.integers(0, 4, 25)))
    cases.append((np.zeros((12, 5)), rng.integers(0, 3, 12)))  # every feature constant
    cases.append((rng.normal(size=(1, 3)), np.array([2])))  # one sample
    cases.append((rng.normal(size=(2, 3)), np.array([0, 1])))  # two samples
    cases.append((np.array([[0.0], [0.0]]), np.array([0, 1])))  # two samples, no split
    cases.append((rng.normal(size=(15, 4)), np.full(15, 3)))  # one class
    cases.append((rng.normal(size=(90, 5)), rng.integers(0, 30, 90)))  # many classes
    sym = np.array([[0, 0], [0, 1], [1, 0], [1, 1]] * 3, dtype=float)  # mirrored ties
    cases.append((sym, np.array([0, 1, 1, 0] * 3)))
    close = np.array([[0.0], [5e-8], [1e-7], [3e-7], [1.0]])  # within FEATURE_THRESHOLD
    cases.append((close, np.array([0, 1, 0, 1, 1])))
    cases.append((np.hstack([x[:, :2], x[:, :2], -x[:, :2]]), rng.integers(0, 3, 30)))
    return cases


@pytest.mark.parametrize("seed", [0, 1, 7, 12345, 2**31 - 2])
def test_adversarial_classification(seed):
    rng = np.random.default_rng(seed)
    for x, y in _adversarial(rng):
        for template in _templates(True):
            assert_exact(template, x, y, seed, rng)
        assert_exact(TREE, x, y.astype(np.int32), seed, rng)
        assert_exact(TREE, x, y > y.min(), seed, rng)  # boolean labels


@pytest.mark.parametrize("seed", [0, 3, 99, 2**31 - 2])
def test_adversarial_regression(seed):
    rng = np.random.default_rng(seed)
    for x, labels in _adversarial(rng):
        n = len(x)
        targets = [
            labels.astype(float),  # few distinct values: ties in improvements
            np.clip(rng.normal(size=(n, 2)), -1, 1),  # clipped: duplicated targets
            np.column_stack([labels, -labels]).astype(float),  # mirrored outputs
            np.full((n, 2), 0.25),  # constant targets
        ]
        for y in targets:
            for template in _templates(False):
                assert_exact(template, x, y, seed, rng)


def test_unsupported_configurations_go_to_the_estimator():
    rng = np.random.default_rng(5)
    x = np.ascontiguousarray(rng.normal(size=(40, 3)), dtype=np.float32)
    y = rng.integers(0, 3, 40)
    for template in (
        DecisionTreeClassifier(splitter="random"),
        DecisionTreeClassifier(max_leaf_nodes=4),
        DecisionTreeClassifier(class_weight="balanced"),
        DecisionTreeClassifier(ccp_alpha=0.01),
        DecisionTreeRegressor(monotonic_cst=[1, 0, 0]),
        DecisionTreeRegressor(criterion="poisson"),
    ):
        assert not fast_tree.supported(template)
        assert fast_tree.grow(template, x, y, 0) is None
        ref = _reference(template, x, y, 3).predict(x)
        assert _same_bits(fit_predict(template, x, y, x, seed=3), ref)
    # labels the classifier path does not mirror: floats, strings, several outputs
    assert fast_tree.grow(TREE, x, y.astype(float), 0) is None
    assert fast_tree.grow(TREE, x, np.array(list("abc" * 14)[:40]), 0) is None
    assert fast_tree.grow(TREE, x, np.column_stack([y, y]), 0) is None
    assert fast_tree.grow(TREE, x.astype(np.float64), y, 0) is None
    for labels in (y.astype(float), np.array(list("abc" * 14)[:40])):
        ref = _reference(TREE, x, labels, 3).predict(x)
        assert np.array_equal(fit_predict(TREE, x, labels, x, seed=3), ref)


def test_the_presets_take_the_fast_path():
    assert fast_tree.supported(TREE) and fast_tree.supported(REGRESSION_TREE)
    fast_tree.set_enabled(False)
    assert not fast_tree.supported(TREE)


def test_the_compiled_builder_is_built_and_grows_the_presets():
    """The install builds it (``setup.py``); without it every fit would fall back, slower."""
    assert compiled_tree.available() and fast_tree.compiled_enabled()
    x = np.ascontiguousarray(np.random.default_rng(0).normal(size=(30, 4)), dtype=np.float32)
    assert fast_tree.compiled_fit_predict(TREE, x, np.arange(30) % 3, x, 0) is not None
    y = np.clip(x[:, :2], -1, 1).astype(np.float64)
    assert fast_tree.compiled_fit_predict(REGRESSION_TREE, x, y, x, 0) is not None
    fast_tree.set_compiled(False)
    assert fast_tree.compiled_fit_predict(TREE, x, np.arange(30) % 3, x, 0) is None
    fast_tree.set_compiled(None)
    fast_tree.set_enabled(False)
    assert not fast_tree.compiled_enabled()


def test_threads_do_not_share_a_seed():
    rng = np.random.default_rng(4)
    x = np.ascontiguousarray(rng.integers(0, 3, (200, 8)), dtype=np.float32)
    y = rng.integers(0, 4, 200)
    seeds = list(range(64))
    expected = [_reference(TREE, x, y, s).predict(x) for s in seeds]
    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(lambda s: fast_tree.tree_fit_predict(TREE, x, y, x, s), seeds))
    assert all(_same_bits(a, b) for a, b in zip(got, expected, strict=True))


def test_switch_and_fit_predict_agree():
    rng = np.random.default_rng(2)
    x, y = rng.normal(size=(80, 12)), rng.integers(0, 5, 80)
    y2 = np.clip(rng.normal(size=(80, 2)), -1, 1)
    out = {}
    for on, compiled in ((True, True), (True, False), (False, None)):
        fast_tree.set_enabled(on)
        fast_tree.set_compiled(compiled)
        assert fast_tree.enabled() is on
        out[on, compiled] = (
            fit_predict(TREE, x[:60], y[:60], x[60:], seed=11),
            fit_predict(REGRESSION_TREE, x[:60], y2[:60], x[60:], seed=11),
        )
    for key in ((True, True), (True, False)):
        for a, b in zip(out[key], out[False, None], strict=True):
            assert _same_bits(a, b)


def _episodes(env_id: str, n_episodes: int, seed: int) -> list[dict]:
    env = SurrogateDeception(gym.make(env_id), lam=0.5, seed=seed)
    env.action_space.seed(seed)
    figures = []
    env.reset(seed=seed)
    while len(figures) < n_episodes:
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
        if terminated or truncated:
            figures.append(info["sadrl"])
            env.reset()
    env.close()
    return figures


@pytest.mark.parametrize("env_id", ["sadrl/AdversarialGridWorld-v0", "sadrl/SharksAndMinnows-v0"])
def test_wrapper_episode_results_unchanged(env_id):
    n = 3 if "Sharks" in env_id else 6
    results = {}
    for on, compiled in ((True, True), (True, False), (False, None)):
        fast_tree.set_enabled(on)
        fast_tree.set_compiled(compiled)
        results[on, compiled] = [_episodes(env_id, n, seed) for seed in (0, 1)]
    assert results[True, True] == results[False, None] == results[True, False]
    assert all(not f["degenerate"] for run in results[True, True] for f in run)


def test_the_compiled_splitter_seed_is_numpys():
    """The splitter's seed, ``RandomState(seed).randint(0, 2**31 - 1)``, computed in C."""
    rng = np.random.default_rng(9)
    seeds = [*range(500), 2**31 - 2, 2**31 - 1, 2**31, 2**32 - 1]
    seeds += rng.integers(0, 2**32, 2000).tolist()
    for seed in seeds:
        assert compiled_tree.splitter_seed(seed) == np.random.RandomState(seed).randint(
            0, 2**31 - 1
        )


def test_the_compiled_path_declines_what_it_cannot_read():
    """Wrong validation arrays and non-finite data go elsewhere, never into the C code."""
    rng = np.random.default_rng(3)
    x = np.ascontiguousarray(rng.normal(size=(50, 3)), dtype=np.float32)
    y = x[:, 0].astype(np.float64)
    good = fast_tree.compiled_fit_predict(REGRESSION_TREE, x, y, x, 0)
    assert good is not None
    for x_val in (x.astype(np.float64), np.asfortranarray(x), np.zeros((10, 1), np.float32)):
        assert fast_tree.compiled_fit_predict(REGRESSION_TREE, x, y, x_val, 0) is None
        assert fast_tree.tree_fit_predict(REGRESSION_TREE, x, y, x_val, 0) is None
    for bad_x, bad_y in ((np.where(x > 1, np.nan, x), y), (x, np.where(y > 1, np.inf, y))):
        bad_x = np.ascontiguousarray(bad_x, dtype=np.float32)
        assert fast_tree.compiled_fit_predict(REGRESSION_TREE, bad_x, bad_y, x, 0) is None
        assert fast_tree.grow(REGRESSION_TREE, bad_x, bad_y, 0) is None
    # the estimator itself handles NaN in X (missing values): fit_predict gives its answer
    nan_x = np.ascontiguousarray(np.where(x > 1, np.nan, x), dtype=np.float32)
    assert fast_tree.tree_fit_predict(REGRESSION_TREE, nan_x, y, x, 0) is None
    # the binding refuses what the C code would misread
    fit = dict(max_depth=3, min_samples_split=2, min_samples_leaf=1, max_features=3)
    fit.update(min_impurity_decrease=0.0, rand_r_state=1)
    with pytest.raises(InvalidParameterError, match="x_val"):
        compiled_tree.fit_predict(x, y.reshape(-1, 1), 0, "squared_error", x_val=x.T, **fit)
    with pytest.raises(InvalidParameterError, match="shapes"):
        compiled_tree.fit_predict(
            x, y.reshape(-1, 1), 0, "squared_error", x_val=x[:, :2].copy(), **fit
        )
    assert compiled_tree.splitter_seed(2**32) is None and compiled_tree.splitter_seed(-1) is None


def test_one_compiled_call_scores_like_the_general_path():
    """Constant training targets (predicted as such), NaN held-out targets (never a hit),
    tolerance boundaries and one-pair training sets, against the estimator's accuracy."""
    rng = np.random.default_rng(8)
    x = rng.normal(size=(20, 3))
    cases = [
        (TREE, np.full(20, 4)),
        (TREE, np.r_[np.full(19, 4), 1]),
        (REGRESSION_TREE, np.full(20, 0.25)),
        (REGRESSION_TREE, np.r_[np.full(19, 0.25), np.nan]),
        (REGRESSION_TREE, np.where(np.arange(20) < 10, 0.0, 0.5)),
        (REGRESSION_TREE, np.column_stack([np.full(20, 0.25)] * 2)),
    ]
    for template, y in cases:
        for n_val in (1, 10, 19):
            for epsilon in (0.0, 0.25, 0.5):
                assert_scored_exact_split(template, x, y, n_val, epsilon, rng)
    # just above FLT_MAX, still rounded to it (finite) by the float32 cast
    x[3, 1] = float.fromhex("0x1.fffffe8p127")
    assert np.isfinite(x.astype(np.float32)).all()
    for n_val in (1, 10, 19):
        assert_scored_exact_split(TREE, x, np.arange(20) % 3, n_val, 0.5, rng)


def assert_scored_exact_split(template, x, y, n_val, epsilon, rng) -> None:
    discrete = is_classifier(template)
    y = np.ascontiguousarray(y, dtype=np.int64 if discrete else np.float64)
    perm = rng.permutation(len(x))
    hits = fit_score(template, x, y, perm, n_val, seed=5, discrete=discrete, epsilon=epsilon)
    train, val = np.sort(perm[n_val:]), np.sort(perm[:n_val])
    if hits is None:  # a NaN target trained on: the general path refuses it
        assert not np.isfinite(y[train]).all()
        with pytest.raises(InvalidParameterError, match="targets must be finite"):
            fit_predict(template, x[train], y[train], x[val], seed=5)
        return
    predicted = fit_predict(template, x[train], y[train], x[val], seed=5)
    assert hits / n_val == surrogate_accuracy(predicted, y[val], discrete=discrete, epsilon=epsilon)


def test_one_compiled_call_declines_what_the_general_path_must_do():
    """Non-finite inputs, other dtypes, a mismatched action kind, a non-tree surrogate:
    None, and the caller takes the general path (which raises or computes)."""
    rng = np.random.default_rng(6)
    x = rng.normal(size=(30, 3))
    labels = rng.integers(0, 3, 30)
    targets = np.clip(rng.normal(size=(30, 2)), -1, 1)
    perm = rng.permutation(30)
    ok = dict(seed=1, discrete=True, epsilon=0.5)
    assert fit_score(TREE, x, labels, perm, 9, **ok) is not None
    for bad in (np.nan, np.inf, 1e39):  # 1e39 is not finite as a float32
        xb = x.copy()
        xb[perm[0], 1] = bad  # held out: the general path refuses it too
        assert fit_score(TREE, xb, labels, perm, 9, **ok) is None
        xb = x.copy()
        xb[perm[-1], 1] = bad  # trained on
        assert fit_score(TREE, xb, labels, perm, 9, **ok) is None
    assert fit_score(TREE, x.astype(np.float32), labels, perm, 9, **ok) is None
    assert fit_score(TREE, x, labels.astype(np.int32), perm, 9, **ok) is None
    assert fit_score(TREE, x, labels, perm.astype(np.int32), 9, **ok) is None
    assert fit_score(TREE, x, labels, perm[::-1], 9, **ok) is None  # not C-ordered
    assert fit_score(TREE, x, labels, perm, 0, **ok) is None
    assert fit_score(TREE, x, labels, perm, 9, seed=2**32, discrete=True, epsilon=0.5) is None
    assert fit_score(TREE, x, labels, perm, 9, seed=1, discrete=False, epsilon=0.5) is None
    assert fit_score(PRESETS["knn"][1](True), x, labels, perm, 9, **ok) is None
    huge = DecisionTreeClassifier(max_depth=2**64 + 1, criterion="gini")  # the estimator's
    assert fit_score(huge, x, labels, perm, 9, **ok) is None  # error, not a wrapped depth
    raw = np.zeros(x.size * 8 + 1, np.uint8)
    unaligned = np.frombuffer(raw.data, np.float64, x.size, offset=1).reshape(x.shape)
    unaligned[...] = x
    assert not unaligned.flags.aligned
    assert fit_score(TREE, unaligned, labels, perm, 9, **ok) is None
    assert fit_score(TREE, x.tolist(), labels, perm, 9, **ok) is None
    regression = dict(seed=1, discrete=False, epsilon=0.5)
    assert fit_score(REGRESSION_TREE, x, targets, perm, 9, **regression) is not None
    assert fit_score(REGRESSION_TREE, x, targets.astype(np.float32), perm, 9, **regression) is None
    fast_tree.set_compiled(False)
    assert fit_score(TREE, x, labels, perm, 9, **ok) is None
    fast_tree.set_compiled(None)
    # the binding refuses what the C code would misread, and a C refusal is None
    args = dict(max_depth=3, min_samples_split=2, min_samples_leaf=1, max_features=3)
    args.update(min_impurity_decrease=0.0, random_state=1, epsilon=0.5)
    with pytest.raises(InvalidParameterError, match="perm"):
        compiled_tree.split_fit_score(x, labels, perm.astype(np.int32), 9, "entropy", **args)
    with pytest.raises(InvalidParameterError, match="shapes"):
        compiled_tree.split_fit_score(x, labels, perm[:20].copy(), 9, "entropy", **args)
    with pytest.raises(InvalidParameterError, match="random_state"):
        compiled_tree.split_fit_score(x, labels, perm, 9, "entropy", **{**args, "random_state": -1})
    with pytest.raises(InvalidParameterError, match="aligned"):
        compiled_tree.split_fit_score(unaligned, labels, perm, 9, "entropy", **args)
    twice = perm.copy()
    twice[0] = twice[1]  # not a permutation
    assert compiled_tree.split_fit_score(x, labels, twice, 9, "entropy", **args) is None


_OTHER_VERSION = """
#include <Python.h>
static PyObject *abi(PyObject *self, PyObject *unused) { return PyLong_FromLong(1); }
static PyMethodDef methods[] = {{"abi", abi, METH_NOARGS, ""}, {NULL, NULL, 0, NULL}};
static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_ctree", NULL, -1, methods};
PyMODINIT_FUNC PyInit__ctree(void) { return PyModule_Create(&module); }
"""


@pytest.mark.parametrize(
    "source",
    [
        "long long sadrl_tree_fit_predict(void) { return 1; }",  # the ctypes library of old
        _OTHER_VERSION,  # a module built from another version of the C file
    ],
)
def test_a_stale_library_is_not_used(tmp_path, source):
    """An editable install not rebuilt after a change of the C file falls back to
    scikit-learn's builder instead of calling a module of another version."""
    import shutil
    import subprocess
    import sysconfig

    if shutil.which("gcc") is None:
        pytest.skip("no C compiler")
    (tmp_path / "stub.c").write_text(source + "\n")
    suffix = sysconfig.get_config_var("EXT_SUFFIX")
    out = tmp_path / f"_ctree{suffix}"
    include = sysconfig.get_paths()["include"]
    subprocess.run(
        ["gcc", "-shared", "-fPIC", f"-I{include}", "-o", str(out), str(tmp_path / "stub.c")],
        check=True,
    )
    assert compiled_tree._load(tmp_path) is None
    assert compiled_tree._load(tmp_path / "missing") is None
    assert compiled_tree._load() is not None  # the package's own, current one
