"""The compiled tree builder (``_ctree.c``), called through ctypes.

``_ctree.c`` is a port of scikit-learn 1.9's depth-first, best-split builder for dense
float32 inputs without sample weights: the same feature draws, sorts, sums and tie-breaks,
so it grows the estimator's tree node for node. It exists for speed: the per-episode
surrogate is fitted thousands of times per run, and scikit-learn's builder spends most of
its time in virtual calls and objects a fit of a hundred samples does not need. The
install builds it (``setup.py``); where it is missing, :func:`available` is False and
:mod:`sadrl.fast_tree` drives scikit-learn's own builder instead.
"""

from __future__ import annotations

import ctypes
import importlib.machinery
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["CRITERIA", "Nodes", "available", "fit_predict", "splitter_seed"]

#: Criterion name -> the builder's code; ``log_loss`` is scikit-learn's name for entropy.
CRITERIA: dict[str, int] = {"squared_error": 0, "entropy": 1, "log_loss": 1, "gini": 2}

_P, _I, _D = ctypes.c_void_p, ctypes.c_int64, ctypes.c_double


def _load() -> ctypes.CDLL | None:
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        path = Path(__file__).with_name("_ctree" + suffix)
        if path.is_file():
            lib = ctypes.CDLL(str(path))
            fn = lib.sadrl_tree_fit_predict
            fn.argtypes = [
                _P, _I, _I,  # X, n_samples, n_features
                _P, _I, _I,  # y, n_outputs, n_classes
                ctypes.c_int, _I, _I, _I,  # criterion, max_depth, min_samples_split/leaf
                _I, _D, ctypes.c_uint32,  # max_features, min_impurity_decrease, rand_r seed
                _P, _I, _P,  # X_val, n_val, out
                _I, _P, _P, _P, _P, _P,  # node capacity and arrays (tests)
            ]  # fmt: skip
            fn.restype = _I
            lib.sadrl_splitter_seed.argtypes = [ctypes.c_uint32]
            lib.sadrl_splitter_seed.restype = _I
            return lib
    return None


_LIB = _load()


def available() -> bool:
    """Whether the compiled builder was built and loaded."""
    return _LIB is not None


def splitter_seed(seed: int) -> int | None:
    """``RandomState(seed).randint(0, 2**31 - 1)``, the seed scikit-learn's splitter
    draws, for ``0 <= seed < 2**32``; None where the builder is not built (or, with
    probability below 2**-7000, a run of rejections the C code does not follow)."""
    if _LIB is None:
        return None
    value = _LIB.sadrl_splitter_seed(seed)
    return None if value < 0 else int(value)


@dataclass(frozen=True)
class Nodes:
    """A grown tree's node arrays, as scikit-learn's ``tree_`` holds them."""

    feature: np.ndarray
    threshold: np.ndarray
    children_left: np.ndarray
    children_right: np.ndarray
    value: np.ndarray


def _ptr(a: np.ndarray) -> int:
    return a.ctypes.data


def fit_predict(
    x: np.ndarray,
    y64: np.ndarray,
    n_classes: int,
    criterion: str,
    *,
    max_depth: int,
    min_samples_split: int,
    min_samples_leaf: int,
    max_features: int,
    min_impurity_decrease: float,
    rand_r_state: int,
    x_val: np.ndarray,
    nodes: bool = False,
) -> tuple[np.ndarray, Nodes | None]:
    """Grow a tree on ``x`` (float32, C-ordered) and ``y64`` (float64, C-ordered,
    ``(n, n_outputs)``; a classifier's encoded labels with ``n_classes`` > 0) and predict
    ``x_val``: the leaf values ``(n_val, n_outputs)`` of a regressor, the class indices
    ``(n_val,)`` of a classifier. ``nodes`` also returns the node arrays (for tests).

    The arguments are those ``BaseDecisionTree._fit`` resolves (see
    :func:`sadrl.fast_tree.grow`); ``rand_r_state`` is the splitter's seed,
    ``RandomState(random_state).randint(0, 2**31 - 1)``.
    """
    if _LIB is None:
        raise RuntimeError("the compiled tree builder is not built")
    n, n_features = x.shape
    n_outputs = y64.shape[1]
    n_val = x_val.shape[0]
    out = np.empty((n_val, n_outputs) if n_classes == 0 else n_val, dtype=np.float64)
    if nodes:
        cap = max(2 * n - 1, 1)
        width = n_outputs * max(n_classes, 1)
        arrays = Nodes(
            np.empty(cap, np.int64),
            np.empty(cap, np.float64),
            np.empty(cap, np.int64),
            np.empty(cap, np.int64),
            np.empty((cap, n_outputs, max(n_classes, 1)), np.float64),
        )
        node_args = [cap] + [_ptr(getattr(arrays, f)) for f in Nodes.__dataclass_fields__]
        assert width * cap == arrays.value.size
    else:
        node_args = [0, None, None, None, None, None]
    count = _LIB.sadrl_tree_fit_predict(
        _ptr(x), n, n_features,
        _ptr(y64), n_outputs, n_classes,
        CRITERIA[criterion], max_depth, min_samples_split, min_samples_leaf,
        max_features, min_impurity_decrease, rand_r_state,
        _ptr(x_val), n_val, _ptr(out),
        *node_args,
    )  # fmt: skip
    if count == -1:
        raise MemoryError("the compiled tree builder ran out of memory")
    if count < 0:
        raise ValueError(f"the compiled tree builder refused its arguments ({count})")
    if not nodes:
        return out, None
    return out, Nodes(*(np.asarray(getattr(arrays, f))[:count] for f in Nodes.__dataclass_fields__))
