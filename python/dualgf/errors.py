"""The exception hierarchy of dualgf.

Every error that dualgf raises on purpose derives from :class:`DualGFError`; input errors
also derive from the matching built-in (``ValueError``, ``TypeError``), so ``except
ValueError`` keeps working. The Rust core raises these same classes.
"""

from __future__ import annotations

__all__ = [
    "DTypeError",
    "DualGFError",
    "ExamplesFileError",
    "FieldFileError",
    "FieldOutputError",
    "InvalidInputError",
    "InvalidSceneError",
    "NonFiniteError",
    "PolicyFileError",
    "SamplingError",
    "ShapeError",
    "UnknownTaskError",
    "UnsupportedError",
]


class DualGFError(Exception):
    """Base class of every dualgf error."""


class InvalidInputError(DualGFError, ValueError):
    """An argument has a value that is not allowed (out of range, wrong kind)."""


class ShapeError(InvalidInputError):
    """An array has the wrong shape."""


class DTypeError(DualGFError, TypeError):
    """An array or value has the wrong type or dtype."""


class NonFiniteError(InvalidInputError):
    """An array holds NaN or infinity."""


class UnknownTaskError(InvalidInputError):
    """A task name that dualgf does not know."""


class InvalidSceneError(InvalidInputError):
    """A scene that cannot be simulated (agent inside an obstacle, outside the arena...)."""


class SamplingError(DualGFError, RuntimeError):
    """Rejection sampling found no valid state (the free space is empty or tiny)."""


class FieldFileError(DualGFError, ValueError):
    """A score-field file that is not a dualgf field, or was made for another task/layout."""


class PolicyFileError(FieldFileError):
    """A policy file that is not a dualgf policy, is damaged, or was made for another
    task, layout or method."""


class ExamplesFileError(InvalidInputError):
    """An examples file (``.npz``) that is not a dualgf examples file or is damaged."""


class FieldOutputError(DualGFError, ValueError):
    """A score field returned something the planner cannot use (wrong shape or dtype, NaN)."""


class UnsupportedError(InvalidInputError):
    """A planner, metric or option was asked of a task family it does not serve (PRM on
    Ball Rearrangement, say)."""
