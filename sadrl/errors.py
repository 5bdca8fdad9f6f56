"""Named exceptions for every user mistake, so callers (and the CLI) can tell them apart."""

from __future__ import annotations

__all__ = [
    "IncompatibleSpaceError",
    "InvalidActionError",
    "InvalidParameterError",
    "MissingTaskOutcomeError",
    "OutputError",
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


class InvalidActionError(InvalidParameterError):
    """An action outside the environment's action space (or not finite) was passed to step."""


class MissingTaskOutcomeError(SadrlError, RuntimeError):
    """``reward="paper"`` needs ``info["task_outcome"]`` on the final step; the env gave none."""


class OutputError(SadrlError, OSError):
    """An output folder cannot be written, or writing would overwrite existing results."""


class RunFailedError(SadrlError, RuntimeError):
    """Some runs of a sweep (or a curriculum) raised; a report would be incomplete."""
