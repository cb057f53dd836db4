"""Argument checks shared by the whole package (each raises a named dualgf error).

Conventions: a value of the wrong Python type or dtype raises ``DTypeError``; a value out
of range ``InvalidInputError``; a wrong shape ``ShapeError``; NaN/inf ``NonFiniteError``.
"""

from __future__ import annotations

import math
import numbers
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from dualgf.errors import DTypeError, InvalidInputError, NonFiniteError, ShapeError
from dualgf.layout import StateLayout

_MAX_SEED = 2**64 - 1

#: The environment variable that sets the memory one call may take (``plan``, sampling), bytes.
MEMORY_LIMIT_ENV = "DUALGF_MEMORY_LIMIT"
#: Share of the machine's available memory one call may take by default.
MEMORY_SHARE = 0.8
#: Resident memory of one environment while a batch runs, bytes (ours: measured 44 KB for
#: Navigation and 79 KB for Ball Rearrangement, over 5000 environments; rounded up).
ENV_BYTES = 100 * 1024


def memory_limit() -> int:
    """The bytes one call (``plan``, sampling examples) may take: ``DUALGF_MEMORY_LIMIT``
    if set, else :data:`MEMORY_SHARE` of the available memory (``/proc/meminfo``'s
    ``MemAvailable``; the physical memory where that file is absent)."""
    override = os.environ.get(MEMORY_LIMIT_ENV)
    if override:
        try:
            return int(float(override))
        except ValueError:
            raise InvalidInputError(
                f"{MEMORY_LIMIT_ENV} must be a number of bytes, got {override!r}"
            ) from None
    available = None
    try:
        with open("/proc/meminfo") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    available = int(line.split()[1]) * 1024
    except OSError:
        pass
    if available is None:
        available = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    return int(MEMORY_SHARE * available)


def check_memory(what: str, need: int, advice: str) -> None:
    """``InvalidInputError`` when ``need`` bytes exceed :func:`memory_limit`, naming ``what``
    and how to split it (``advice``)."""
    limit = memory_limit()
    if need > limit:
        raise InvalidInputError(
            f"{what} need about {need / 2**30:.2f} GiB, more than the limit of "
            f"{limit / 2**30:.2f} GiB ({MEMORY_LIMIT_ENV} sets it; by default "
            f"{MEMORY_SHARE:.0%} of the available memory): {advice}"
        )


def check_file_creatable(
    path: Path, error: type[Exception] = InvalidInputError, what: str = "write"
) -> None:
    """Fail unless a file can be created at ``path``: not a folder, and its first existing
    folder takes new files (probed: ``os.access`` says yes to root in ``/proc``). The
    missing folders below that one are left for the writer to make."""
    name = repr(str(path))
    if path.is_dir():
        raise error(f"cannot {what} {name}: it is a folder, not a file")
    folder = path.absolute().parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        raise error(f"cannot {what} {name}: {str(folder)!r} is not a folder")
    try:
        with tempfile.TemporaryFile(dir=folder, prefix=".dualgf-probe-"):
            pass
    except OSError as exc:
        raise error(
            f"cannot {what} {name}: no file can be created in {str(folder)!r} "
            f"({exc.strerror or exc})"
        ) from None


#: How the planner evaluates a pair of loaded fields (``plan(..., field_backend=...)``):
#: ``"auto"`` natively in Rust for the networks the core implements (every shipped field),
#: else as Python callbacks; ``"native"`` natively or an error; ``"python"`` always the
#: callbacks (the PyTorch modules, called once per step on the whole batch).
FIELD_BACKENDS: tuple[str, ...] = ("auto", "native", "python")


def check_field_backend(backend: object) -> str:
    """One of :data:`FIELD_BACKENDS`."""
    if backend == "torchscript":
        raise InvalidInputError(
            "field_backend 'torchscript' is gone with TorchScript (torch >= 2.16 has none); "
            "'python' calls the PyTorch modules back once per step"
        )
    if not isinstance(backend, str) or backend not in FIELD_BACKENDS:
        choices = ", ".join(map(repr, FIELD_BACKENDS))
        raise InvalidInputError(f"field_backend must be one of {choices}, got {backend!r}")
    return backend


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


def check_int(name: str, value: object, *, minimum: int, maximum: int | None = None) -> int:
    """An integer (not bool) in ``[minimum, maximum]``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise DTypeError(f"{name} must be an int, got {type(value).__name__} {value!r}")
    if value < minimum or (maximum is not None and value > maximum):
        bound = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
        raise InvalidInputError(f"{name} must be {bound}, got {value}")
    return int(value)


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


def check_noise_level(name: str, value: object, *, allow_none: bool = False) -> float | None:
    """A VE-SDE noise level: a finite real number (not bool) in (0, 1], or ``None`` where
    ``allow_none`` (the caller's default level)."""
    if value is None and allow_none:
        return None
    if (
        isinstance(value, bool)
        or not isinstance(value, numbers.Real)
        or not (math.isfinite(value) and 0.0 < value <= 1.0)
    ):
        none = "None or " if allow_none else ""
        raise InvalidInputError(f"{name} must be {none}a number in (0, 1], got {value!r}")
    return float(value)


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
