"""Fit-and-predict for the per-episode surrogate trees, without the estimator's overhead.

A depth-3 tree on a few dozen pairs is grown in tens of microseconds by scikit-learn's
compiled builder, but ``DecisionTreeClassifier.fit`` spends several times that in
Python around it: a new ``RandomState`` per fit (about 0.1 ms), target checks
(``type_of_target``), class encoding, parameter resolution and the estimator object.
:func:`grow` drives the same compiled pieces (``Tree``, ``BestSplitter``, the criterion
and ``DepthFirstTreeBuilder``) with exactly the arguments ``BaseDecisionTree._fit``
would pass them, and a reseeded ``RandomState`` that yields the same splitter seed as
``RandomState(random_state)``, so the tree, and every prediction, is the one the
estimator grows for the same ``random_state``, bit for bit.

Where it is built, :mod:`sadrl.compiled_tree` (a port of that builder to C for the
squared-error, entropy and Gini criteria) grows the same tree faster still:
:func:`tree_fit_predict` takes it for every case it ports and scikit-learn's pieces for
the rest. (A tree builder in numpy was considered and measured first: one level of a
vectorised split search on a Sharks-and-Minnows episode costs several times what the
compiled builder spends on a whole level, so it could not beat it on the depth-7
regressor.)

Those pieces are private to scikit-learn, and the port follows this version's code, so
both paths are used only for the scikit-learn versions they were checked against
(:data:`VERIFIED_SKLEARN`) and only for the configurations they mirror (:func:`plan`);
anything else returns ``None`` and the caller fits the estimator itself.
"""

from __future__ import annotations

import math
import numbers
import threading
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import sklearn
from sklearn.tree import DecisionTreeClassifier, DecisionTreeRegressor

from sadrl import compiled_tree

__all__ = [
    "VERIFIED_SKLEARN",
    "GrownTree",
    "TreePlan",
    "compiled_enabled",
    "compiled_fit_predict",
    "enabled",
    "grow",
    "plan",
    "set_compiled",
    "set_enabled",
    "split_fit_score",
    "supported",
    "tree_fit_predict",
]

#: scikit-learn versions (major, minor) whose ``BaseDecisionTree._fit`` this module mirrors.
VERIFIED_SKLEARN: tuple[tuple[int, int], ...] = ((1, 9),)

#: Criteria mirrored here (``poisson`` is left out: the estimator checks its targets).
_CLASSIFIER_CRITERIA = frozenset({"gini", "entropy", "log_loss"})
_REGRESSOR_CRITERIA = frozenset({"squared_error", "absolute_error"})


def _version() -> tuple[int, int] | None:
    try:
        major, minor = sklearn.__version__.split(".")[:2]
        return int(major), int(minor)
    except ValueError:
        return None


try:  # the compiled pieces BaseDecisionTree._fit uses; absent or moved: no fast path
    from sklearn.tree._classes import CRITERIA_CLF, CRITERIA_REG, DENSE_SPLITTERS
    from sklearn.tree._tree import DepthFirstTreeBuilder, Tree

    _AVAILABLE = _version() in VERIFIED_SKLEARN
except ImportError:  # pragma: no cover - another scikit-learn layout
    _AVAILABLE = False

#: One RandomState per thread, reseeded per fit: ``RandomState(seed)`` costs ~0.1 ms,
#: ``seed(seed)`` on an existing one ~2 us, and both give the same stream.
_LOCAL = threading.local()

#: Where set (tests, measurements), overrides :data:`_AVAILABLE`.
_FORCED: bool | None = None

#: Where set, chooses between the compiled builder and scikit-learn's.
_COMPILED: bool | None = None

#: ``sklearn.tree._utils.RAND_R_MAX``, the bound of the splitter's seed draw.
_RAND_R_MAX = 0x7FFFFFFF

#: Integer parameters from here on are left to the estimator (which refuses them).
_INT64_LIMIT = 2**63


def _splitter_seed(seed: int) -> int:
    """The seed ``Splitter.init`` draws: ``RandomState(seed).randint(0, RAND_R_MAX)``
    (computed by the compiled builder where built: the same number, without reseeding
    a RandomState)."""
    value = compiled_tree.splitter_seed(seed)
    return int(_random_state(seed).randint(0, _RAND_R_MAX)) if value is None else value


def enabled() -> bool:
    """Whether the fast path is in use (a verified scikit-learn, not switched off)."""
    return _AVAILABLE if _FORCED is None else (_FORCED and _AVAILABLE)


def set_enabled(value: bool | None) -> None:
    """Switch the fast path off (False), back on (True) or to its default (None)."""
    global _FORCED
    _FORCED = value


def compiled_enabled() -> bool:
    """Whether the fast path grows its trees with :mod:`sadrl.compiled_tree` (built, the
    fast path on, not switched off) rather than scikit-learn's builder."""
    return enabled() and _COMPILED is not False and compiled_tree.available()


def set_compiled(value: bool | None) -> None:
    """Use the compiled builder (True, where built), scikit-learn's (False) or the default
    (None): for the tests and benchmarks that compare the two."""
    global _COMPILED
    _COMPILED = value


@dataclass(frozen=True)
class TreePlan:
    """The template's parameters as ``BaseDecisionTree._fit`` resolves them (less the
    parts that depend on the data: max_features, min_samples_* fractions)."""

    classifier: bool
    criterion: str
    max_depth: int
    min_samples_split: int | float
    min_samples_leaf: int | float
    min_weight_fraction_leaf: float
    max_features: Any
    min_impurity_decrease: float


def plan(template: Any) -> TreePlan | None:
    """The :class:`TreePlan` of a plain, unfitted scikit-learn tree template, or None
    where the template uses an option this module does not mirror."""
    kind = type(template)
    if kind is DecisionTreeClassifier:
        classifier, criteria = True, _CLASSIFIER_CRITERIA
    elif kind is DecisionTreeRegressor:
        classifier, criteria = False, _REGRESSOR_CRITERIA
    else:
        return None
    p = template.__dict__
    criterion = p.get("criterion")
    if not (isinstance(criterion, str) and criterion in criteria):
        return None
    if (
        p.get("splitter") != "best"
        or p.get("max_leaf_nodes") is not None
        or p.get("monotonic_cst") is not None
        or p.get("ccp_alpha") != 0.0
        or (classifier and p.get("class_weight") is not None)
    ):
        return None
    max_depth = p.get("max_depth")
    if max_depth is None:
        max_depth = np.iinfo(np.int32).max
    elif not isinstance(max_depth, numbers.Integral) or not 1 <= max_depth < _INT64_LIMIT:
        return None
    return TreePlan(
        classifier=classifier,
        criterion=criterion,
        max_depth=int(max_depth),
        min_samples_split=p.get("min_samples_split", 2),
        min_samples_leaf=p.get("min_samples_leaf", 1),
        min_weight_fraction_leaf=float(p.get("min_weight_fraction_leaf", 0.0)),
        max_features=p.get("max_features"),
        min_impurity_decrease=float(p.get("min_impurity_decrease", 0.0)),
    )


def supported(template: Any) -> bool:
    """Whether :func:`tree_fit_predict` handles ``template`` (on this scikit-learn)."""
    return enabled() and plan(template) is not None


def _max_features(spec: Any, n_features: int) -> int | None:
    """``max_features`` resolved as ``BaseDecisionTree._fit`` does (None: not mirrored)."""
    if spec is None:
        return n_features
    if isinstance(spec, str):
        if spec == "sqrt":
            return max(1, int(np.sqrt(n_features)))
        if spec == "log2":
            return max(1, int(np.log2(n_features)))
        return None
    if isinstance(spec, numbers.Integral) and not isinstance(spec, bool):
        return int(spec)
    if isinstance(spec, numbers.Real) and 0.0 < spec <= 1.0:
        return max(1, int(spec * n_features))
    return None


def _random_state(seed: int) -> np.random.RandomState:
    state = getattr(_LOCAL, "state", None)
    if state is None:
        state = _LOCAL.state = np.random.RandomState()
    state.seed(seed)
    return state


@dataclass(frozen=True)
class GrownTree:
    """A tree grown by :func:`grow`: scikit-learn's ``Tree`` and, for a classifier, the
    class labels its outputs index (``classes_`` of the estimator)."""

    tree: Any
    classes: np.ndarray | None
    n_outputs: int

    def predict(self, x: np.ndarray) -> np.ndarray:
        """``DecisionTree*.predict`` on float32, C-ordered ``x``."""
        proba = self.tree.predict(x)
        if self.classes is not None:
            return self.classes.take(np.argmax(proba, axis=1), axis=0)
        return proba[:, 0] if self.n_outputs == 1 else proba[:, :, 0]


class _Fit(NamedTuple):
    """One fit's arguments as ``BaseDecisionTree._fit`` resolves them for the builder
    (a tuple: built once per episode, where a frozen dataclass costs microseconds)."""

    plan: TreePlan
    y64: np.ndarray
    classes: np.ndarray | None
    n_classes: np.ndarray
    n_outputs: int
    n_features: int
    max_features: int
    min_samples_leaf: int
    min_samples_split: int
    min_weight_leaf: float


def _resolve(template: Any, x_train: np.ndarray, y_train: np.ndarray, seed: int) -> _Fit | None:
    """The builder's arguments for this fit, or None where the case is not mirrored."""
    p = plan(template)
    if p is None or not enabled():
        return None
    if not (isinstance(seed, numbers.Integral) and 0 <= seed < 2**32):
        return None
    if x_train.ndim != 2 or x_train.dtype != np.float32 or not x_train.flags.c_contiguous:
        return None
    n_samples, n_features = x_train.shape
    y = np.asarray(y_train)
    if n_samples == 0 or n_features == 0 or len(y) != n_samples:
        return None
    if not np.isfinite(x_train).all():
        return None  # the estimator handles NaN (missing values) and refuses inf
    classes = None
    if p.classifier:
        # one output of integer (or boolean) labels: what check_classification_targets
        # accepts without question; anything else goes to the estimator
        if y.ndim != 1 or y.dtype.kind not in "biu":
            return None
        classes, encoded = np.unique(y, return_inverse=True)
        n_classes = np.array([classes.shape[0]], dtype=np.intp)
        y64 = np.ascontiguousarray(encoded.reshape(-1, 1), dtype=np.float64)
        n_outputs = 1
    else:
        if y.ndim not in (1, 2) or y.dtype.kind not in "biuf":
            return None
        y64 = np.ascontiguousarray(y.reshape(-1, 1) if y.ndim == 1 else y, dtype=np.float64)
        if not np.isfinite(y64).all():
            return None  # the estimator refuses these
        n_outputs = y64.shape[1]
        n_classes = np.ones(n_outputs, dtype=np.intp)
    sizes = _sizes(p, n_samples, n_features)
    if sizes is None:
        return None
    return _Fit(p, y64, classes, n_classes, n_outputs, n_features, *sizes)


def _sizes(p: TreePlan, n_samples: int, n_features: int) -> tuple[int, int, int, float] | None:
    """``max_features``, ``min_samples_leaf``, ``min_samples_split`` and
    ``min_weight_leaf`` as ``BaseDecisionTree._fit`` resolves them for ``n_samples``
    training samples; None where this module does not mirror the case (the estimator is
    left to grow or refuse it)."""
    max_features = _max_features(p.max_features, n_features)
    if max_features is None or not 1 <= max_features <= n_features:
        return None
    leaf = p.min_samples_leaf
    min_samples_leaf = leaf if isinstance(leaf, numbers.Integral) else math.ceil(leaf * n_samples)
    split = p.min_samples_split
    if isinstance(split, numbers.Integral):
        min_samples_split = split
    else:
        min_samples_split = max(2, math.ceil(split * n_samples))
    min_samples_split = max(min_samples_split, 2 * min_samples_leaf)
    if max(min_samples_leaf, min_samples_split) >= _INT64_LIMIT:
        return None
    min_weight_leaf = p.min_weight_fraction_leaf * n_samples
    return max_features, int(min_samples_leaf), int(min_samples_split), min_weight_leaf


def grow(template: Any, x_train: np.ndarray, y_train: np.ndarray, seed: int) -> GrownTree | None:
    """Grow ``template``'s tree with ``random_state=seed``, as
    ``clone(template).set_params(random_state=seed).fit(x_train, y_train)`` would (its
    ``tree_``), with scikit-learn's compiled pieces; None where this case is not mirrored
    (the caller then fits the estimator).

    ``x_train`` must be float32, C-ordered and finite (what the estimator's own checks
    produce).
    """
    fit = _resolve(template, x_train, y_train, seed)
    return None if fit is None else _grow(fit, x_train, seed)


def _grow(fit: _Fit, x_train: np.ndarray, seed: int) -> GrownTree:
    p = fit.plan
    n_samples, n_features = x_train.shape
    if p.classifier:
        criterion = CRITERIA_CLF[p.criterion](fit.n_outputs, fit.n_classes)
    else:
        criterion = CRITERIA_REG[p.criterion](fit.n_outputs, n_samples)
    splitter = DENSE_SPLITTERS["best"](
        criterion,
        fit.max_features,
        fit.min_samples_leaf,
        fit.min_weight_leaf,
        _random_state(seed),
        None,
    )
    tree = Tree(n_features, fit.n_classes, fit.n_outputs)
    builder = DepthFirstTreeBuilder(
        splitter,
        fit.min_samples_split,
        fit.min_samples_leaf,
        fit.min_weight_leaf,
        p.max_depth,
        p.min_impurity_decrease,
    )
    builder.build(tree, x_train, fit.y64, None, None)
    return GrownTree(tree, fit.classes, fit.n_outputs)


def _compiled_applies(fit: _Fit) -> bool:
    """Whether :mod:`sadrl.compiled_tree` grows this fit (built, switched on, a criterion
    it ports, no minimum leaf weight)."""
    n = len(fit.y64)
    width = fit.n_outputs if not fit.plan.classifier else int(fit.n_classes[0])
    return (
        compiled_enabled()
        and fit.plan.criterion in compiled_tree.CRITERIA
        and fit.min_weight_leaf == 0.0
        and n * max(fit.n_features, fit.n_outputs) <= compiled_tree.MAX_CELLS
        and width * 2 * n <= compiled_tree.MAX_CELLS
    )


def compiled_fit_predict(
    template: Any,
    x_train: np.ndarray,
    y_train: np.ndarray,
    x_val: np.ndarray,
    seed: int,
    *,
    nodes: bool = False,
) -> tuple[np.ndarray, compiled_tree.Nodes | None] | None:
    """The estimator's predictions of ``x_val`` from the compiled builder (and, with
    ``nodes``, its node arrays); None where the compiled builder does not grow the case."""
    if x_val.ndim != 2 or x_val.dtype != np.float32 or not x_val.flags.c_contiguous:
        return None
    fit = _resolve(template, x_train, y_train, seed)
    if fit is None or x_val.shape[1] != x_train.shape[1] or not _compiled_applies(fit):
        return None
    return _compiled(fit, x_train, x_val, seed, nodes)


def _compiled(
    fit: _Fit, x_train: np.ndarray, x_val: np.ndarray, seed: int, nodes: bool = False
) -> tuple[np.ndarray, compiled_tree.Nodes | None]:
    p = fit.plan
    n_classes = int(fit.n_classes[0]) if p.classifier else 0
    out, arrays = compiled_tree.fit_predict(
        x_train,
        fit.y64,
        n_classes,
        p.criterion,
        max_depth=p.max_depth,
        min_samples_split=fit.min_samples_split,
        min_samples_leaf=fit.min_samples_leaf,
        max_features=fit.max_features,
        min_impurity_decrease=p.min_impurity_decrease,
        rand_r_state=_splitter_seed(seed),
        x_val=x_val,
        nodes=nodes,
    )
    if fit.classes is not None:
        out = fit.classes.take(out.astype(np.intp), axis=0)
    elif fit.n_outputs == 1:
        out = out[:, 0]
    return out, arrays


def tree_fit_predict(
    template: Any, x_train: np.ndarray, y_train: np.ndarray, x_val: np.ndarray, seed: int
) -> np.ndarray | None:
    """Fit and predict ``x_val`` (float32, C-ordered, finite) as the estimator would: with
    the compiled builder where it applies, else :func:`grow`; None where neither mirrors
    the case."""
    if x_val.ndim != 2 or x_val.dtype != np.float32 or not x_val.flags.c_contiguous:
        return None
    fit = _resolve(template, x_train, y_train, seed)
    if fit is None or x_val.shape[1] != x_train.shape[1]:
        return None
    if _compiled_applies(fit):
        return _compiled(fit, x_train, x_val, seed)[0]
    return _grow(fit, x_train, seed).predict(x_val)


def split_fit_score(
    template: Any,
    x: np.ndarray,
    y: np.ndarray,
    perm: np.ndarray,
    n_val: int,
    seed: int,
    *,
    discrete: bool,
    epsilon: float,
) -> int | None:
    """Equation 2's numerator for one episode in one compiled call: fit ``template``'s
    tree (``random_state=seed``) on ``x[perm[n_val:]]`` and count the pairs of
    ``x[perm[:n_val]]`` whose action in ``y`` it predicts (equal labels where
    ``discrete``, else every output within ``epsilon``), each part in ascending order
    as :func:`sadrl.deception.split_indices` gives it. The count
    :func:`sadrl.surrogates.fit_predict` and :func:`sadrl.deception.surrogate_accuracy`
    give, without their Python around the fit.

    ``x``: the episode's observations, float64 and C-ordered; ``y``: int64 labels for a
    classifier, float64 targets for a regressor (what ``EpisodeScorer`` builds). None
    where the compiled builder does not grow the case or the data need the general path.
    """
    p = plan(template)
    if p is None or p.classifier != discrete or not compiled_enabled():
        return None
    if p.criterion not in compiled_tree.CRITERIA or p.min_weight_fraction_leaf != 0.0:
        return None
    if not (isinstance(seed, numbers.Integral) and 0 <= seed < 2**32):
        return None
    if not all(isinstance(a, np.ndarray) and a.flags.c_contiguous for a in (x, y, perm)):
        return None
    if not (x.flags.aligned and y.flags.aligned and perm.flags.aligned):
        return None
    if x.ndim != 2 or x.dtype != np.float64 or len(y) != len(x):
        return None
    want, dims = (np.int64, (1,)) if discrete else (np.float64, (1, 2))
    if y.dtype != want or y.ndim not in dims:
        return None
    if perm.dtype != np.int64 or perm.shape != (len(x),):
        return None
    n, n_features = x.shape
    if n_features == 0 or not 1 <= n_val < n:
        return None
    sizes = _sizes(p, n - n_val, n_features)
    if sizes is None:
        return None
    max_features, min_samples_leaf, min_samples_split, _ = sizes
    return compiled_tree.split_fit_score(
        x,
        y,
        perm,
        n_val,
        p.criterion,
        max_depth=p.max_depth,
        min_samples_split=min_samples_split,
        min_samples_leaf=min_samples_leaf,
        max_features=max_features,
        min_impurity_decrease=p.min_impurity_decrease,
        random_state=int(seed),
        epsilon=float(epsilon),
    )
