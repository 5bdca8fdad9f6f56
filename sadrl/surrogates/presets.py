"""Surrogate models: the plug-in point (anything with fit/predict) and named presets.

A surrogate is refitted from scratch on every episode, so the wrapper keeps one
*template* and :func:`fit_predict` clones it, seeds the clone and fits it.
"""

from __future__ import annotations

import copy
import warnings
from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import numpy as np
import sklearn
from gymnasium import spaces
from sklearn.base import clone, is_classifier, is_regressor
from sklearn.exceptions import ConvergenceWarning
from sklearn.linear_model import LogisticRegression, Ridge
from sklearn.neighbors import KNeighborsClassifier, KNeighborsRegressor
from sklearn.neural_network import MLPClassifier, MLPRegressor
from sklearn.tree import DecisionTreeClassifier, DecisionTreeRegressor

from sadrl.errors import IncompatibleSpaceError, InvalidParameterError, UnknownNameError

__all__ = [
    "PRESETS",
    "SURROGATES",
    "Surrogate",
    "default_surrogate",
    "fit_predict",
    "is_discrete_space",
    "make_surrogate",
]


@runtime_checkable
class Surrogate(Protocol):
    """What the wrapper needs of a surrogate: scikit-learn's estimator interface."""

    def fit(self, X: np.ndarray, y: np.ndarray) -> Any: ...

    def predict(self, X: np.ndarray) -> np.ndarray: ...


def _forest(discrete: bool) -> Surrogate:
    # Imported here: the ensemble module is the slowest of these to import.
    from sklearn.ensemble import RandomForestClassifier, RandomForestRegressor

    cls = RandomForestClassifier if discrete else RandomForestRegressor
    return cls(n_estimators=20, max_depth=7, n_jobs=1)


def _only(discrete_ok: bool, factory: Callable[[], Surrogate]) -> Callable[[bool], Surrogate]:
    def make(discrete: bool) -> Surrogate:
        if discrete != discrete_ok:
            kind = "continuous" if discrete_ok else "discrete"
            raise IncompatibleSpaceError(f"this preset cannot predict {kind} actions")
        return factory()

    return make


#: Preset name -> (description, factory taking ``discrete`` and returning a template).
SURROGATES: dict[str, tuple[str, Callable[[bool], Surrogate]]] = {
    "tree": (
        "decision tree classifier, depth 3, entropy (paper, discrete actions)",
        _only(True, lambda: DecisionTreeClassifier(max_depth=3, criterion="entropy")),
    ),
    "regression-tree": (
        "decision tree regressor, depth 7 (paper, continuous actions)",
        _only(False, lambda: DecisionTreeRegressor(max_depth=7)),
    ),
    "random-forest": ("random forest of 20 trees, depth 7 (either action kind)", _forest),
    "knn": (
        "k-nearest neighbours, k = 5 (capped at the training size)",
        lambda d: KNeighborsClassifier(n_neighbors=5) if d else KNeighborsRegressor(n_neighbors=5),
    ),
    "linear": (
        "logistic regression (discrete) or ridge regression (continuous)",
        lambda d: LogisticRegression(max_iter=500) if d else Ridge(alpha=1.0),
    ),
    "mlp": (
        "small MLP, one hidden layer of 32 units",
        lambda d: (MLPClassifier if d else MLPRegressor)(hidden_layer_sizes=(32,), max_iter=300),
    ),
}
#: The old name of :data:`SURROGATES` (surrogate presets; experiments' scales are presets too).
PRESETS = SURROGATES


def is_discrete_space(action_space: spaces.Space) -> bool:
    """True for ``Discrete``, False for ``Box``; other spaces are not supported."""
    if isinstance(action_space, spaces.Discrete):
        return True
    if isinstance(action_space, spaces.Box):
        return False
    raise IncompatibleSpaceError(
        f"SAD-RL surrogates support Discrete and Box action spaces, not {action_space}"
    )


def default_surrogate(action_space: spaces.Space) -> str:
    """The paper's choice: ``tree`` for discrete actions, ``regression-tree`` for continuous."""
    return "tree" if is_discrete_space(action_space) else "regression-tree"


def make_surrogate(spec: str | Surrogate | None, action_space: spaces.Space) -> Surrogate:
    """Resolve a preset name, an estimator, or None (the default) to a surrogate template.

    Raises :class:`UnknownNameError` for an unknown preset and
    :class:`IncompatibleSpaceError` when the surrogate cannot predict these actions
    (a classifier for continuous actions, a regressor for discrete ones).
    """
    discrete = is_discrete_space(action_space)
    if spec is None:
        spec = default_surrogate(action_space)
    if isinstance(spec, str):
        if spec not in SURROGATES:
            raise UnknownNameError(f"unknown surrogate {spec!r}; presets: {', '.join(SURROGATES)}")
        try:
            return SURROGATES[spec][1](discrete)
        except IncompatibleSpaceError as err:
            raise IncompatibleSpaceError(f"surrogate {spec!r}: {err}") from None
    if not (callable(getattr(spec, "fit", None)) and callable(getattr(spec, "predict", None))):
        raise InvalidParameterError(
            f"a surrogate needs fit and predict methods; got {type(spec).__name__}"
        )
    if discrete and is_regressor(spec):
        raise IncompatibleSpaceError(
            f"{type(spec).__name__} is a regressor and cannot predict discrete actions"
        )
    if not discrete and is_classifier(spec):
        raise IncompatibleSpaceError(
            f"{type(spec).__name__} is a classifier and cannot predict continuous actions"
        )
    if type(spec) in _PLAIN_TREES:  # the fast fit path skips scikit-learn's own checks
        try:
            spec._validate_params()
        except ValueError as err:
            raise InvalidParameterError(f"{type(spec).__name__}: {err}") from None
    return spec


def _fresh(template: Surrogate, seed: int) -> Surrogate:
    """A new, unfitted copy of ``template`` with ``random_state`` set where it has one."""
    try:
        model = clone(template)
    except TypeError:  # not a scikit-learn estimator: a deep copy is the closest thing
        model = copy.deepcopy(template)
    get_params = getattr(model, "get_params", None)
    if get_params is not None and "random_state" in get_params():
        model.set_params(random_state=seed)
    return model


#: Tree classes whose fit/predict may skip scikit-learn's input checks (see below).
_PLAIN_TREES = (DecisionTreeClassifier, DecisionTreeRegressor)


def _tree_fit_predict(
    template: Surrogate, x_train: np.ndarray, y_train: np.ndarray, x_val: np.ndarray, seed: int
) -> np.ndarray:
    """The fast path for the paper's tiny per-episode trees; the same predictions.

    scikit-learn's checks cost more than growing a depth-3 tree on a few dozen pairs:
    cloning, parameter validation and input conversion. The template is unfitted and
    :func:`make_surrogate` validated its parameters, so a shallow copy,
    ``skip_parameter_validation`` and the estimator's public ``check_input=False`` on
    float32 C-ordered, finite inputs (what the checks would have produced) give the
    tree the checked path would give.
    """
    x_train = np.ascontiguousarray(x_train, dtype=np.float32)
    x_val = np.ascontiguousarray(x_val, dtype=np.float32)
    if not (np.isfinite(x_train).all() and np.isfinite(x_val).all()):
        raise InvalidParameterError("surrogate inputs must be finite (got NaN or inf)")
    if y_train.dtype.kind == "f" and not np.isfinite(y_train).all():
        # the estimator's own check, which check_input=False skips
        raise InvalidParameterError("surrogate targets must be finite (got NaN or inf)")
    model = copy.copy(template)
    model.random_state = seed
    with sklearn.config_context(skip_parameter_validation=True, assume_finite=True):
        model.fit(x_train, y_train, check_input=False)
        return np.asarray(model.predict(x_val, check_input=False))


def fit_predict(
    template: Surrogate,
    x_train: np.ndarray,
    y_train: np.ndarray,
    x_val: np.ndarray,
    *,
    seed: int,
) -> np.ndarray:
    """Fit a fresh, seeded copy of ``template`` on the train part and predict ``x_val``.

    Two rules keep every preset defined on tiny episodes: training actions that are
    all the same are predicted as that action (some classifiers refuse one class), and
    a k-NN surrogate uses at most as many neighbours as there are training samples.
    """
    y_train = np.asarray(y_train)
    if y_train.ndim == 1 and np.all(y_train == y_train[0]):
        return np.repeat(y_train[:1], len(x_val), axis=0)
    if type(template) in _PLAIN_TREES:
        return _tree_fit_predict(template, x_train, y_train, x_val, seed)
    model = _fresh(template, seed)
    n_neighbors = getattr(model, "n_neighbors", None)
    if isinstance(n_neighbors, int) and n_neighbors > len(x_train):
        model.set_params(n_neighbors=len(x_train))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        model.fit(x_train, y_train)
    return np.asarray(model.predict(x_val))
