"""Surrogates: the presets and the fit/predict plug-in point, over scikit-learn's
public estimator API (:mod:`.presets`)."""

from __future__ import annotations

from sadrl.surrogates.presets import (
    PRESETS,
    SURROGATES,
    Surrogate,
    default_surrogate,
    fit_predict,
    is_discrete_space,
    make_surrogate,
)

__all__ = [
    "PRESETS",
    "SURROGATES",
    "Surrogate",
    "default_surrogate",
    "fit_predict",
    "is_discrete_space",
    "make_surrogate",
]
