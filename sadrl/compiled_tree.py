"""The compiled tree builder (``_ctree.c``), as the extension module ``sadrl._ctree``.

``_ctree.c`` is a port of scikit-learn 1.9's depth-first, best-split builder for dense
float32 inputs without sample weights: the same feature draws, sorts, sums and tie-breaks,
so it grows the estimator's tree node for node. It exists for speed: the per-episode
surrogate is fitted thousands of times per run, and scikit-learn's builder spends most of
its time in virtual calls and objects a fit of a hundred samples does not need. Two
helpers of the per-episode scoring sit beside it: one call that splits an episode, fits,
predicts and counts equation 2's hits (:func:`split_fit_score`), and the joint bin counts
of :func:`sadrl.deception.action_entropy` (:func:`bin_counts`). ``_ctree_module.c`` is
their Python interface (arrays through the buffer protocol, not ctypes: its conversions
cost a microsecond per array, a tenth of a grid-world episode's scoring). The install
builds it (``setup.py``); where it is missing, :func:`available` is False and
:mod:`sadrl.fast_tree` drives scikit-learn's own builder instead.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import platform
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import numpy as np

from sadrl.errors import InvalidParameterError, SadrlError

__all__ = [
    "CRITERIA",
    "Nodes",
    "available",
    "bin_counts",
    "fit_predict",
    "split_fit_score",
    "splitter_seed",
]

#: Criterion name -> the builder's code; ``log_loss`` is scikit-learn's name for entropy.
CRITERIA: dict[str, int] = {"squared_error": 0, "entropy": 1, "log_loss": 1, "gini": 2}

#: The C file's ``SADRL_CTREE_ABI``: a module built from another version is not used.
ABI = 4

#: Machines on which the builder was checked bit for bit against scikit-learn's wheel
#: (elsewhere scikit-learn's own arithmetic may be fused, e.g. FMA on arm64).
VERIFIED_MACHINES = frozenset({"x86_64", "AMD64"})

#: The C code refuses inputs with more cells than this (``n * n_features``, ``n * n_outputs``).
MAX_CELLS = 1 << 30


def _load(directory: Path | None = None) -> ModuleType | None:
    """The module built into ``directory`` (this package's by default), or None where it
    is missing, stale (another :data:`ABI`) or unloadable."""
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        path = (directory or Path(__file__).parent) / ("_ctree" + suffix)
        if not path.is_file():
            continue
        try:
            spec = importlib.util.spec_from_file_location("sadrl._ctree", path)
            if spec is None or spec.loader is None:
                return None
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            if module.abi() != ABI:
                return None
        except (ImportError, OSError, AttributeError):
            return None
        return module
    return None


_LIB = _load()


def available() -> bool:
    """Whether the compiled builder was built, loaded, and is verified on this machine."""
    return _LIB is not None and platform.machine() in VERIFIED_MACHINES


def splitter_seed(seed: int) -> int | None:
    """``RandomState(seed).randint(0, 2**31 - 1)``, the seed scikit-learn's splitter
    draws, for ``0 <= seed < 2**32``; None where the builder is not built (or, with
    probability below 2**-7000, a run of rejections the C code does not follow)."""
    if _LIB is None or not 0 <= seed < 2**32:
        return None
    value = _LIB.splitter_seed(seed)
    return None if value < 0 else int(value)


@dataclass(frozen=True)
class Nodes:
    """A grown tree's node arrays, as scikit-learn's ``tree_`` holds them."""

    feature: np.ndarray
    threshold: np.ndarray
    children_left: np.ndarray
    children_right: np.ndarray
    value: np.ndarray


def _check(a: np.ndarray, dtype: type, name: str, ndim: tuple[int, ...] = (2,)) -> None:
    """The C code reads ``a`` as a C-ordered ``dtype`` buffer of ``ndim`` dimensions:
    anything else is an error."""
    if not (
        isinstance(a, np.ndarray)
        and a.ndim in ndim
        and a.dtype == dtype
        and a.flags.c_contiguous
        and a.flags.aligned
    ):
        dims = " or ".join(f"{d}-D" for d in ndim)
        kind = np.dtype(dtype).name
        raise InvalidParameterError(f"{name} must be an aligned, C-ordered {dims} {kind} array")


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
        raise SadrlError("the compiled tree builder is not built")
    _check(x, np.float32, "x")
    _check(y64, np.float64, "y64")
    _check(x_val, np.float32, "x_val")
    n, n_features = x.shape
    n_outputs = y64.shape[1]
    n_val = x_val.shape[0]
    if len(y64) != n or x_val.shape[1] != n_features:
        raise InvalidParameterError(
            f"shapes do not fit: x {x.shape}, y64 {y64.shape}, x_val {x_val.shape}"
        )
    out = np.empty((n_val, n_outputs) if n_classes == 0 else n_val, dtype=np.float64)
    if nodes:
        cap = max(2 * n - 1, 1)
        arrays = Nodes(
            np.empty(cap, np.int64),
            np.empty(cap, np.float64),
            np.empty(cap, np.int64),
            np.empty(cap, np.int64),
            np.empty((cap, n_outputs, max(n_classes, 1)), np.float64),
        )
        node_arrays = tuple(getattr(arrays, f) for f in Nodes.__dataclass_fields__)
    else:
        node_arrays = None
    count = _LIB.tree_fit_predict(
        x, y64, n_classes, CRITERIA[criterion], max_depth, min_samples_split,
        min_samples_leaf, max_features, min_impurity_decrease, rand_r_state, x_val, out,
        node_arrays,
    )  # fmt: skip
    if count == -1:
        raise MemoryError("the compiled tree builder ran out of memory")
    if count < 0:
        raise InvalidParameterError(f"the compiled tree builder refused its arguments ({count})")
    if not nodes:
        return out, None
    return out, Nodes(*(np.asarray(getattr(arrays, f))[:count] for f in Nodes.__dataclass_fields__))


def split_fit_score(
    x: np.ndarray,
    y: np.ndarray,
    perm: np.ndarray,
    n_val: int,
    criterion: str,
    *,
    max_depth: int,
    min_samples_split: int,
    min_samples_leaf: int,
    max_features: int,
    min_impurity_decrease: float,
    random_state: int,
    epsilon: float,
) -> int | None:
    """One episode's split, fit, predict and equation-2 count in one call.

    ``x`` (float64, ``(n, n_features)``) and ``y`` (a classifier's int64 labels, or a
    regressor's float64 targets, ``(n,)`` or ``(n, n_outputs)``) are split as
    :func:`sadrl.deception.split_indices` splits them: ``perm[:n_val]`` held out, the
    rest trained on, each part in ascending order. The tree is the estimator's with
    ``random_state`` (float32 inputs, labels encoded as ``np.unique`` does, one-dimensional
    targets that are all the same predicted as such, as :func:`sadrl.surrogates.fit_predict`
    rules), and the result is the number of held-out pairs it predicts: equal labels, or
    every output within ``epsilon``. None where the C code declines the case (values that
    are not finite in float32, a seed it does not follow): the caller takes the general
    path, which gives the case's answer or its error. The tree parameters are those
    ``BaseDecisionTree._fit`` resolves for the training part.
    """
    if _LIB is None:
        raise SadrlError("the compiled tree builder is not built")
    classify = criterion != "squared_error"
    _check(x, np.float64, "x")
    _check(perm, np.int64, "perm", (1,))
    _check(y, np.int64 if classify else np.float64, "y", (1,) if classify else (1, 2))
    n = len(x)
    if len(y) != n or len(perm) != n or not 1 <= n_val < n:
        raise InvalidParameterError(
            f"shapes do not fit: x {x.shape}, y {y.shape}, perm {perm.shape}, n_val {n_val}"
        )
    if not 0 <= random_state < 2**32:
        raise InvalidParameterError(f"random_state must lie in [0, 2**32), got {random_state}")
    count = _LIB.split_fit_score(
        x, y, perm, n_val, CRITERIA[criterion], max_depth, min_samples_split,
        min_samples_leaf, max_features, min_impurity_decrease, random_state, epsilon,
    )  # fmt: skip
    if count == -1:
        raise MemoryError("the compiled tree builder ran out of memory")
    return None if count < 0 else int(count)


def bin_counts(actions: np.ndarray, low: np.ndarray, high: np.ndarray, bins: int) -> np.ndarray:
    """:func:`sadrl.deception.action_entropy`'s joint bin counts for continuous actions
    (``(n, dims)`` float64; ``low``, ``high``: float64, one bound per dimension): the
    count of every one of the ``bins**dims`` joint bins, dimension 0 most significant,
    each value binned exactly as that function bins it with numpy."""
    if _LIB is None:
        raise SadrlError("the compiled tree builder is not built")
    _check(actions, np.float64, "actions")
    _check(low, np.float64, "low", (1,))
    _check(high, np.float64, "high", (1,))
    dims = actions.shape[1]
    if low.shape != (dims,) or high.shape != (dims,) or bins < 1:
        raise InvalidParameterError(
            f"bounds {low.shape}, {high.shape} and {bins} bins do not fit {actions.shape}"
        )
    counts = np.empty(bins**dims, dtype=np.int64)
    if _LIB.bin_counts(actions, low, high, bins, counts) < 0:
        raise InvalidParameterError("the compiled bin counter refused its arguments")
    return counts
