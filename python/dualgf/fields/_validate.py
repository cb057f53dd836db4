"""Argument checks shared by training and export.

Conventions (as in the rest of dualgf): a value of the wrong Python type or dtype
raises ``DTypeError``; a value out of range raises ``InvalidInputError``; a wrong
shape ``ShapeError``; NaN/inf ``NonFiniteError``.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from dualgf.errors import DTypeError, InvalidInputError, NonFiniteError, ShapeError
from dualgf.layout import StateLayout

from .constants import KINDS

#: Largest seed accepted (seeds feed numpy's SeedSequence; dualgf's seeds are u64).
MAX_SEED = 2**64 - 1


def check_int(name: str, value: object, *, minimum: int, maximum: int | None = None) -> int:
    """An integer (not bool) in ``[minimum, maximum]``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise DTypeError(f"{name} must be an int, got {type(value).__name__} {value!r}")
    if value < minimum or (maximum is not None and value > maximum):
        bound = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
        raise InvalidInputError(f"{name} must be {bound}, got {value}")
    return int(value)


def check_seed(seed: object) -> int:
    """A non-negative int below 2**64 (bools are refused)."""
    return check_int("seed", seed, minimum=0, maximum=MAX_SEED)


def check_float(
    name: str, value: object, *, low: float, high: float, low_open: bool, high_open: bool
) -> float:
    """A finite real number (not bool) in the given interval."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise DTypeError(f"{name} must be a number, got {type(value).__name__} {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise NonFiniteError(f"{name} must be finite, got {x}")
    below = x <= low if low_open else x < low
    above = x >= high if high_open else x > high
    if below or above:
        lo, hi = ("(" if low_open else "["), (")" if high_open else "]")
        raise InvalidInputError(f"{name} must be in {lo}{low}, {high}{hi}, got {x}")
    return x


def check_kind(kind: object) -> str:
    """``'target'`` or ``'support'``."""
    if kind not in KINDS:
        raise InvalidInputError(f"kind must be one of {KINDS}, got {kind!r}")
    return str(kind)


def check_task(task: object) -> str:
    """A non-empty task name."""
    if not isinstance(task, str):
        raise DTypeError(f"task must be a str, got {type(task).__name__} {task!r}")
    if not task.strip():
        raise InvalidInputError("task must be a non-empty string")
    return task


def check_layout(layout: object, *, agent_dim: int, dim: int | None = None) -> StateLayout:
    """Parse ``layout`` and check that it agrees with ``agent_dim`` (and ``dim``)."""
    if not isinstance(layout, str):
        raise DTypeError(f"layout must be a signature str, got {type(layout).__name__}")
    parsed = StateLayout.parse(layout)
    if parsed.agent_dim != agent_dim:
        raise InvalidInputError(
            f"agent_dim {agent_dim} disagrees with layout {layout!r} "
            f"(agent width {parsed.agent_dim})"
        )
    if dim is not None and parsed.dim != dim:
        raise ShapeError(f"state width {dim} disagrees with layout {layout!r} (width {parsed.dim})")
    return parsed


def check_states(states: object) -> np.ndarray:
    """A finite, non-empty 2-D float array; returned as C-contiguous float32."""
    if not isinstance(states, np.ndarray):
        raise DTypeError(f"states must be a numpy.ndarray, got {type(states).__name__}")
    if not np.issubdtype(states.dtype, np.floating):
        raise DTypeError(f"states must be a float array, got dtype {states.dtype}")
    if states.ndim != 2:
        raise ShapeError(f"states must be 2-D (N, d), got shape {states.shape}")
    if states.shape[0] < 1 or states.shape[1] < 1:
        raise ShapeError(f"states must be non-empty, got shape {states.shape}")
    with np.errstate(over="ignore"):
        out = np.ascontiguousarray(states, dtype=np.float32)
    finite = np.isfinite(out).all(axis=1)
    if not finite.all():
        bad = np.flatnonzero(~finite)
        raise NonFiniteError(
            f"states contain NaN or infinity (as float32) in {bad.size} rows, first row {bad[0]}"
        )
    return out
