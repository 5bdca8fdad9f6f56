"""Named exceptions for every user mistake, so callers (and the CLI) can tell them apart."""

from __future__ import annotations

from gymnasium.error import ResetNeeded

__all__ = [
    "ConfigMismatchError",
    "CorruptFileError",
    "Detached",
    "HorizonError",
    "IncompatibleEnvError",
    "IncompatibleSpaceError",
    "InvalidActionError",
    "InvalidObservationError",
    "InvalidParameterError",
    "MissingTaskOutcomeError",
    "OutputError",
    "ResetNeededError",
    "RunClaimedError",
    "RunFailedError",
    "SadrlError",
    "UnknownNameError",
]


class SadrlError(Exception):
    """Base class of every error sadrl raises for bad input."""


class InvalidParameterError(SadrlError, ValueError):
    """A constructor or config argument is out of range or inconsistent."""


class UnknownNameError(InvalidParameterError):
    """A name (environment id, algorithm, surrogate preset, ...) is not known."""


class IncompatibleSpaceError(InvalidParameterError):
    """A component cannot handle the action or observation space it was given."""


class IncompatibleEnvError(InvalidParameterError):
    """An env breaks a rule the wrappers rely on (e.g. it sets ``info["sadrl"]`` itself,
    the key the wrapper writes its figures to)."""


class InvalidActionError(InvalidParameterError):
    """An action outside the environment's action space (or not finite) was passed to step."""


class MissingTaskOutcomeError(SadrlError, RuntimeError):
    """``reward="paper"`` needs ``info["task_outcome"]`` on the final step; the env gave none."""


class OutputError(SadrlError, OSError):
    """An output folder cannot be written, or writing would overwrite existing results."""


class RunFailedError(SadrlError, RuntimeError):
    """Some runs of a sweep (or a curriculum) raised; a report would be incomplete."""


class HorizonError(InvalidParameterError):
    """An episode ran longer than the horizon H of equation 1 (which would flip its sign)."""


class InvalidObservationError(InvalidParameterError):
    """An observation the surrogate cannot score (NaN or infinite values)."""


class ResetNeededError(SadrlError, ResetNeeded):
    """``step`` was called after the episode ended, without ``reset``."""


class RunClaimedError(OutputError):
    """Another live process is building this run folder (it holds the claim)."""


class ConfigMismatchError(OutputError):
    """A finished run or reproduction was made with other settings than those requested."""


class CorruptFileError(SadrlError, OSError):
    """A result file (config, model, episode table, ...) is empty, truncated or unreadable."""


class Detached(SadrlError):
    """Tasks were submitted to a cluster and left running (``--detach``): not a failure;
    the same command run again collects them. The CLI prints it and exits 0."""
