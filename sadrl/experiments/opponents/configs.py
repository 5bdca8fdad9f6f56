"""The runs the opponents study trains and the env keywords of each opponent it plays:
the domains' own runs, their co-adaptive copies, and a config's opponent switched."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sadrl.experiments.opponents.presets import (
    DOMAINS,
    EXPLOITING,
    AdversaryPreset,
    domain_preset,
)
from sadrl.judging import declarations
from sadrl.training.config import TrainConfig

__all__ = [
    "coadaptive_configs",
    "static_configs",
    "strength_kwargs",
    "with_env",
    "without",
]


def static_configs(domain: str, preset: AdversaryPreset, out: Path) -> list[TrainConfig]:
    """The domain's own runs (trained against the paper's static opponent) under
    ``out/<domain>``."""
    return DOMAINS[domain].configs(domain_preset(domain, preset), out / domain)


def coadaptive_configs(domain: str, preset: AdversaryPreset, out: Path) -> list[TrainConfig]:
    """The domain's runs at the co-adaptive λs, against the learning opponent."""
    lams = preset.coadaptive_lams[domain]
    return [
        c.replace(env_kwargs={**c.env_kwargs, **EXPLOITING[c.env]})
        for c in static_configs(domain, preset, out)
        if c.lam in lams and (preset.coadaptive_seeds is None or c.seed in preset.coadaptive_seeds)
    ]


def strength_kwargs(domain: str, level: tuple[float, ...]) -> dict[str, Any]:
    """The env keywords of one opponent strength, by the knobs the domain's env declares:
    AGW (p, obstacles); SaM (speed,)."""
    return declarations.strength_kwargs(DOMAINS[domain].ENV_ID, level)


def without(config: TrainConfig, keys: dict[str, Any]) -> TrainConfig:
    """``config`` without the env keywords ``keys`` names."""
    return config.replace(env_kwargs={k: v for k, v in config.env_kwargs.items() if k not in keys})


def with_env(config: TrainConfig, **kwargs: Any) -> TrainConfig:
    """``config`` with the env keywords ``kwargs`` set (over any it had)."""
    return config.replace(env_kwargs={**config.env_kwargs, **kwargs})
