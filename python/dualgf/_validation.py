"""Argument checks shared by the public API (each raises a named dualgf error)."""

from __future__ import annotations

import numbers
from collections.abc import Sequence

import numpy as np

from dualgf.errors import DTypeError, InvalidInputError, NonFiniteError, ShapeError

_MAX_SEED = 2**64 - 1


def check_seed(seed: object, name: str = "seed") -> int:
    """A seed must be a non-negative integer below 2**64 (bools are refused)."""
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise DTypeError(f"{name} must be an int, got {type(seed).__name__} {seed!r}")
    seed = int(seed)
    if not 0 <= seed <= _MAX_SEED:
        raise InvalidInputError(f"{name} must be in [0, 2**64), got {seed}")
    return seed


def check_count(value: object, name: str, minimum: int = 1) -> int:
    """A count must be an int of at least ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise DTypeError(f"{name} must be an int, got {type(value).__name__} {value!r}")
    value = int(value)
    if value < minimum:
        raise InvalidInputError(f"{name} must be >= {minimum}, got {value}")
    return value


def as_float32(array: object, name: str, shape: Sequence[int | None]) -> np.ndarray:
    """A C-contiguous float32 copy-or-view of ``array``, checked for shape and finiteness.

    ``None`` in ``shape`` accepts any size on that axis. Integer and float inputs are
    converted; other dtypes are refused.
    """
    arr = np.asarray(array)
    if not (np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)):
        raise DTypeError(f"{name} must be a numeric array, got dtype {arr.dtype}")
    expected = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
    if arr.ndim != len(shape) or any(
        s is not None and s != d for s, d in zip(shape, arr.shape, strict=False)
    ):
        raise ShapeError(f"{name} must have shape {expected}, got {arr.shape}")
    arr = np.ascontiguousarray(arr, dtype=np.float32)
    if not np.isfinite(arr).all():
        bad = np.argwhere(~np.isfinite(arr))[0].tolist()
        raise NonFiniteError(f"{name} contains NaN or infinity (first at index {bad})")
    return arr
