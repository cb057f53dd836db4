"""What ships with the package: the fields of every task and the learned policies."""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

from dualgf.errors import FieldFileError
from dualgf.planners import LEARNED_PLANNERS
from dualgf.registry import FAMILIES, family_of, get_family
from dualgf.tasks import get_task

__all__ = ["load_shipped_fields", "runnable_planners", "shipped_field_path", "shipped_policy_path"]


def shipped_field_path(task: str, kind: str, field_set: str = "state") -> Path:
    """The file of the ``kind`` field of ``field_set`` (``"state"``, or ``"image"``: App.
    D.4's fields over pictures) that ships for ``task`` (a task name; a family name is
    accepted for families whose tasks share their fields)."""
    if task in FAMILIES:
        task = FAMILIES[task].tasks[0]
    family = family_of(task)
    folder = resources.files("dualgf") / "data" / "fields"
    path = Path(str(folder / family.shipped_field(task, kind, field_set)))
    if not path.exists():
        raise FieldFileError(f"no shipped {kind} field for {task!r} (looked for {path})")
    return path


def load_shipped_fields(
    task: str = "navigation-dynamic", field_set: str = "state"
) -> tuple[Any, Any]:
    """The target and support fields of ``field_set`` (see :func:`shipped_field_path`)
    that ship with the package for ``task`` (a task name; a family name is accepted for
    families whose tasks share their fields)."""
    from dualgf.fields import load_field  # torch, imported when a field is first loaded

    target, support = (
        load_field(shipped_field_path(task, kind, field_set), kind=kind)
        for kind in ("target", "support")
    )
    return target, support


def shipped_policy_path(planner: str, task: str) -> Path:
    """Where the package keeps the policy of learned baseline ``planner`` for ``task`` (the
    file may not exist: not every policy ships)."""
    return Path(str(resources.files("dualgf") / "data" / "policies" / f"{planner}-{task}.zip"))


def runnable_planners(task: str) -> tuple[str, ...]:
    """The planners of ``task``'s family that run with no training: all but the learned
    baselines whose policy for ``task`` does not ship."""
    info = get_task(task)
    return tuple(
        p
        for p in get_family(info.family).planners
        if p not in LEARNED_PLANNERS or shipped_policy_path(p, info.name).exists()
    )
