"""A learned goal recogniser: an opponent no method ever trains against.

A classifier, fitted on the prefixes of 70 % of an agent's own episodes (split by
episode, seeded), names the real goal among the sorted candidates from a prefix; it is
scored on the other 30 %, where its class probabilities are a posterior like the
cost-difference recogniser's (:func:`posteriors`). Its inputs at prefix k
(:func:`prefix_features`): the position and the displacement from the start, the steps
so far, and for each candidate its cell, its cost difference and that cost's change
over the last :data:`LOOKBACK` steps. Two families: gradient boosting on those inputs,
and the suite's sequence model (a random forest) on them and the inputs of the last
:data:`~sadrl.adversaries.families.SEQUENCE_WINDOW` prefixes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sadrl.adversaries.cost_difference import DecoyEpisode, costs
from sadrl.adversaries.families import SEQUENCE_WINDOW, family, fit_single_threaded
from sadrl.deception import split_indices
from sadrl.errors import InvalidParameterError

__all__ = ["LEARNED", "LOOKBACK", "TEST_FRACTION", "posteriors", "prefix_features"]

#: The learned recognisers: name -> (suite family, prefixes it sees beyond the current).
LEARNED: dict[str, tuple[str, int]] = {
    "boosting": ("boosting", 0),
    "sequence": ("sequence", SEQUENCE_WINDOW),
}
#: Steps over which a candidate's change of cost difference is an input.
LOOKBACK = 3
#: The share of episodes the recogniser is scored on.
TEST_FRACTION = 0.3
#: The cost of a walled-off candidate, as an input (finite for the models).
_WALLED = 50.0


def prefix_features(episode: DecoyEpisode, *, distance: str = "shortest") -> np.ndarray:
    """The recogniser's inputs at every prefix k = 0..T: (T + 1, 5 + 4 (K + 1))."""
    cells = np.asarray(episode.cells, dtype=float)
    size = float(max(episode.width, episode.height))
    cost = np.minimum(costs(episode, distance=distance), _WALLED)
    earlier = np.vstack([np.repeat(cost[:1], LOOKBACK, axis=0), cost])[: len(cost)]
    k = np.arange(len(cells), dtype=float)[:, None]
    cand = np.asarray(episode.candidates, dtype=float).reshape(1, -1) / size
    return np.hstack(
        [
            cells / size,
            (cells - cells[0]) / size,
            k / 100.0,
            np.repeat(cand, len(cells), axis=0),
            cost,
            cost - earlier,
        ]
    )


def _windowed(features: np.ndarray, window: int) -> np.ndarray:
    """Each prefix's inputs, then those of the ``window`` prefixes before it (zeros
    before the start), then the share of the window that exists."""
    if window == 0:
        return features
    parts = [features]
    for lag in range(1, window + 1):
        lagged = np.zeros_like(features)
        lagged[lag:] = features[:-lag]
        parts.append(lagged)
    have = np.minimum(np.arange(len(features)), window)[:, None] / window
    return np.hstack([*parts, have])


def posteriors(
    episodes: Sequence[DecoyEpisode],
    name: str,
    *,
    seed: int = 0,
    distance: str = "shortest",
) -> dict[int, np.ndarray]:
    """Fit the learned recogniser ``name`` (:data:`LEARNED`) on the prefixes of 70 % of
    ``episodes`` and return, for each held-out episode (by its index), its posterior
    over the candidates after every prefix (T + 1, K + 1)."""
    if name not in LEARNED:
        raise InvalidParameterError(f"unknown learned recogniser {name!r}; choose {list(LEARNED)}")
    if len(episodes) < 4:
        raise InvalidParameterError("a learned recogniser needs at least 4 episodes")
    sizes = {len(e.candidates) for e in episodes}
    if len(sizes) != 1:
        raise InvalidParameterError("every episode must have the same number of candidates")
    n_classes = sizes.pop()
    fam, window = LEARNED[name]
    inputs = [_windowed(prefix_features(e, distance=distance), window) for e in episodes]
    train, test = split_indices(len(episodes), TEST_FRACTION, np.random.default_rng(seed))
    x = np.vstack([inputs[i] for i in train])
    y = np.concatenate([np.full(len(inputs[i]), episodes[i].real) for i in train])
    result: dict[int, np.ndarray] = {}
    if len(np.unique(y)) == 1:  # one class seen: it is named with certainty
        for i in test:
            post = np.zeros((len(inputs[i]), n_classes))
            post[:, int(y[0])] = 1.0
            result[int(i)] = post
        return result
    model = fit_single_threaded(family(fam).estimator(True, seed), x, y)
    classes = np.asarray(model.classes_, dtype=np.int64)
    # one predict over every held-out prefix (a model's rows are scored independently:
    # the same numbers as one call per episode, without 90 calls' set-up each)
    proba = model.predict_proba(np.vstack([inputs[i] for i in test]))
    ends = np.cumsum([len(inputs[i]) for i in test])
    for i, part in zip(test, np.split(proba, ends[:-1]), strict=True):
        post = np.zeros((len(part), n_classes))
        post[:, classes] = part
        result[int(i)] = post
    return result
