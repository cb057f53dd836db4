"""The tasks dualgf knows, the family of each, their state layouts and constants."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from types import MappingProxyType

from dualgf import _core
from dualgf.errors import DTypeError, UnknownTaskError
from dualgf.layout import StateLayout

__all__ = ["TASKS", "StateLayout", "TaskInfo", "get_task", "tasks_of"]

#: ``task -> family`` for every task, in the paper's order.
_FAMILY_OF: dict[str, str] = dict((task, family) for family, task in _core.tasks())

#: Names of every task, in the paper's order.
TASKS: tuple[str, ...] = tuple(_FAMILY_OF)


@dataclass(frozen=True)
class TaskInfo:
    """A task: its name, its family (tasks of one family share a world, a scene type and
    a state layout rule), its state layout and its physical constants (SI units)."""

    name: str
    family: str
    layout: StateLayout
    config: Mapping[str, float]
    #: Support examples drawn per shared condition (Navigation: agents per obstacle
    #: layout, App. A.1; 1 where states share no condition).
    support_group: int = 1

    @property
    def horizon(self) -> int:
        """Steps per episode."""
        return int(self.config["horizon"])

    @property
    def v_max(self) -> float:
        """Speed limit, m/s."""
        return float(self.config["v_max"])

    @property
    def dt(self) -> float:
        """Duration of one step, s."""
        return float(self.config["dt"])

    @property
    def position_scale(self) -> float:
        """Metres per normalised unit of position."""
        return float(self.config["position_scale"])


@cache
def _info(name: str) -> TaskInfo:
    return TaskInfo(
        name=name,
        family=_FAMILY_OF[name],
        layout=StateLayout.from_core(_core.task_layout(name)),
        config=MappingProxyType(_core.task_config(name)),
        support_group=_core.task_support_group(name),
    )


def get_task(name: str) -> TaskInfo:
    """The :class:`TaskInfo` of task ``name`` (one of :data:`TASKS`)."""
    if not isinstance(name, str):
        raise DTypeError(f"task must be a str, got {type(name).__name__} {name!r}")
    if name not in _FAMILY_OF:
        raise UnknownTaskError(f"unknown task {name!r}; known tasks: {', '.join(TASKS)}")
    return _info(name)


def tasks_of(family: str) -> tuple[str, ...]:
    """The tasks of ``family``, in the paper's order."""
    return tuple(task for task, f in _FAMILY_OF.items() if f == family)
