"""The fields a planner reads, from what ``dualgf.plan`` takes: the shipped ones, the exact
ones, files, ScoreFields or callables; checked against the task and, where the core
implements their networks, fused into one native evaluator."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

from dualgf.errors import DTypeError, FieldFileError, InvalidInputError, UnsupportedError
from dualgf.layout import StateLayout
from dualgf.registry import get_family
from dualgf.shipped import load_shipped_fields
from dualgf.tasks import TaskInfo

from .export import load_field
from .field import ScoreField
from .native import native_fields

__all__ = ["FieldLike", "fuse", "prepare_fields", "resolve_field", "resolve_fields"]

#: A ScoreField, a path to a field file, or any callable ``float32[B, d] -> float32[B, d_a]``.
FieldLike = Any


def resolve_field(value: FieldLike, kind: str, info: TaskInfo) -> Any:
    """One field for the ``kind`` slot of ``info``'s planner: a path loaded, a ScoreField
    checked against the task (kind, layout, task), any other callable as it is."""
    if isinstance(value, str | os.PathLike):
        value = load_field(value, kind=kind)
    if isinstance(value, ScoreField):
        if value.kind != kind:
            raise FieldFileError(f"the {kind} field slot got a {value.kind!r} field")
        if not get_family(info.family).field_fits(StateLayout.parse(value.layout), info, kind):
            raise FieldFileError(
                f"the {kind} field was made for layout {value.layout!r}, task {info.name!r} "
                f"has {info.layout.signature!r}"
            )
        if value.task not in (info.name, info.family):
            raise FieldFileError(
                f"the {kind} field was made for task {value.task!r}, not {info.name!r}"
            )
    elif not callable(value):
        raise DTypeError(
            f"the {kind} field must be a ScoreField, a path or a callable, got {value!r}"
        )
    return value


def resolve_fields(fields: Sequence[FieldLike] | None, info: TaskInfo) -> tuple[Any, Any]:
    """``(target, support)`` from what ``plan`` takes: ``None`` (the shipped fields),
    ``"exact"`` (the family's exact fields) or a pair of fields."""
    if fields is None:
        target, support = load_shipped_fields(info.name)
    elif isinstance(fields, str) and fields == "exact":
        return get_family(info.family).exact_fields(info.name)
    else:
        if isinstance(fields, str | os.PathLike | bytes):
            raise InvalidInputError(
                f"fields must be a pair (target, support) or 'exact', got {fields!r:.80}"
            )
        if not isinstance(fields, Sequence):
            raise DTypeError(
                "fields must be a pair (target, support) or 'exact', got "
                f"{type(fields).__name__} {fields!r:.60}"
            )
        if len(fields) != 2:
            raise InvalidInputError(
                f"fields must be a pair (target, support) or 'exact', got {len(fields)} items"
            )
        target, support = fields
    return resolve_field(target, "target", info), resolve_field(support, "support", info)


#: The last fused pair: ``(target, support, backend, fused)``. One entry, so memory stays
#: flat however many fields a process loads; a repeated plan with the same fields reuses it.
_LAST_FUSED: list[tuple[Any, Any, str, Any]] = []


def fuse(target: Any, support: Any, backend: str = "auto") -> Any:
    """Both loaded fields as one native evaluator when both are
    :class:`dualgf.fields.ScoreField` of networks the core implements and ``backend`` is
    ``"auto"`` or ``"native"``; else ``None`` (two Python callbacks)."""
    if backend == "python":
        return None
    if not (isinstance(target, ScoreField) and isinstance(support, ScoreField)):
        if backend == "native":
            raise UnsupportedError(
                "field_backend='native' needs two loaded field files (ScoreFields), "
                f"got {type(target).__name__} and {type(support).__name__}"
            )
        return None
    if _LAST_FUSED and _LAST_FUSED[0][:3] == (target, support, backend):
        return _LAST_FUSED[0][3]
    try:
        fused = native_fields(target, support)
    except FieldFileError:
        # The core refuses a description PyTorch could build: with "auto", PyTorch evaluates.
        if backend == "native":
            raise
        fused = None
    if fused is None and backend == "native":
        names = [f.metadata.get("network", {}).get("name", "?") for f in (target, support)]
        raise UnsupportedError(
            f"the core has no native evaluator for these networks ({' / '.join(names)}) or it "
            "disagrees with PyTorch on them; use field_backend='auto' or 'python'"
        )
    if fused is None:
        return None
    _LAST_FUSED[:] = [(target, support, backend, fused)]
    return fused


def prepare_fields(
    fields: Sequence[FieldLike] | None,
    info: TaskInfo,
    num_envs: int,
    details: dict[str, Any],
    *,
    fuse_them: bool = True,
    backend: str = "auto",
    support_t: float | None = None,
) -> tuple[Any, Any, Any]:
    """``(target, support, fused)``: the fields resolved (the support at noise level
    ``support_t`` if given), fused into one native evaluator (see
    :data:`dualgf._validation.FIELD_BACKENDS`) when ``fuse_them`` and they can be (else
    ``fused`` is ``None``), warmed up, and described in ``details``."""
    target, support = resolve_fields(fields, info)
    if support_t is not None:
        if not hasattr(support, "at_noise_level"):
            raise UnsupportedError(
                "support_t needs a loaded support field (a ScoreField or a field file) or "
                f"the exact fields, got {type(support).__name__}"
            )
        support = support.at_noise_level(support_t)
    fused = fuse(target, support, backend) if fuse_them else None
    for f in (target, support) if fused is None else (fused,):
        if hasattr(f, "warm_up"):
            f.warm_up(num_envs)
    details["fields"] = {
        k: getattr(f, "metadata", repr(f)) for k, f in (("target", target), ("support", support))
    }
    details["fused_fields"] = fused is not None
    details["field_backend"] = "callbacks" if fused is None else "native"
    return target, support, fused
