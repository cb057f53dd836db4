"""The tasks dualgf knows, their state layouts and their constants."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from types import MappingProxyType

from dualgf import _core
from dualgf.errors import DTypeError, UnknownTaskError

__all__ = ["TASKS", "StateLayout", "TaskInfo", "get_task"]

#: The family of tasks that share one world and state layout (and so one pair of fields).
NAVIGATION_FAMILY = "navigation"

#: Names of every task, in the paper's order.
TASKS: tuple[str, ...] = tuple(_core.navigation_tasks())


@dataclass(frozen=True)
class StateLayout:
    """How a flat state ``s = [s_a, s_c]`` is laid out (§4.4 of the paper).

    The first ``agent_dim`` entries are the agent part that the planner moves; the rest is
    the condition (goal, obstacles). ``blocks`` names each part in order.
    """

    agent_dim: int
    blocks: tuple[tuple[str, int], ...]

    @property
    def dim(self) -> int:
        """Full state dimension ``d``."""
        return sum(width for _, width in self.blocks)

    @property
    def signature(self) -> str:
        """A stable text form, stored in example and field files to refuse mismatches."""
        return ",".join(f"{name}:{width}" for name, width in self.blocks)


@dataclass(frozen=True)
class TaskInfo:
    """A task: its name, its family (tasks of one family share a world, a state layout and
    so score fields), its state layout and physical constants (SI units)."""

    name: str
    family: str
    layout: StateLayout
    config: Mapping[str, float]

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
def _navigation_info(name: str) -> TaskInfo:
    agent_dim, blocks = _core.navigation_layout()
    layout = StateLayout(agent_dim=agent_dim, blocks=tuple((n, w) for n, w in blocks))
    return TaskInfo(
        name=name,
        family=NAVIGATION_FAMILY,
        layout=layout,
        config=MappingProxyType(_core.navigation_config()),
    )


def get_task(name: str) -> TaskInfo:
    """The :class:`TaskInfo` of task ``name`` (one of :data:`TASKS`)."""
    if not isinstance(name, str):
        raise DTypeError(f"task must be a str, got {type(name).__name__} {name!r}")
    if name not in TASKS:
        raise UnknownTaskError(f"unknown task {name!r}; known tasks: {', '.join(TASKS)}")
    return _navigation_info(name)
