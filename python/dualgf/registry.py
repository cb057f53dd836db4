"""The registry of task families: names and string entry points, loaded on first use.

It sits in the bottom layer with the tasks, so that any layer can look a family up.

A family is a plug-in (``TaskFamily``) in a module of its own; the registry names where it
lives (``"module:attribute"``, as Gymnasium registers environments), so the layers below
the families (fields, examples, planners) find a family's settings without importing any
family module, and a family's module is imported only when it is first asked for::

    from dualgf.registry import family_of
    family_of("tracking").name          # "navigation"
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from importlib import import_module
from typing import TYPE_CHECKING

from dualgf import _core
from dualgf.errors import InvalidInputError, UnknownTaskError
from dualgf.tasks import get_task

if TYPE_CHECKING:
    from dualgf.families.base import TaskFamily

__all__ = ["FAMILIES", "family_of", "get_family", "register_family"]

#: ``family name -> "module:attribute"`` of its ``TaskFamily`` (the one table a new family is
#: added to; the Rust core must know the family's name).
ENTRY_POINTS: dict[str, str] = {
    "navigation": "dualgf.families.navigation:NAVIGATION",
    "balls": "dualgf.families.balls:BALLS",
    "rooms": "dualgf.families.rooms:ROOMS",
}

_LOADED: dict[str, TaskFamily] = {}


def register_family(name: str, entry_point: str) -> None:
    """Registers the family ``name`` (a family of the Rust core) at ``entry_point``,
    ``"module:attribute"``."""
    if name in ENTRY_POINTS:
        raise InvalidInputError(f"a family called {name!r} is registered already")
    if name not in {family for family, _ in _core.tasks()}:
        raise InvalidInputError(f"the core has no family {name!r}")
    if entry_point.count(":") != 1:
        raise InvalidInputError(f"an entry point is 'module:attribute', got {entry_point!r}")
    ENTRY_POINTS[name] = entry_point


def get_family(name: str) -> TaskFamily:
    """The family called ``name`` (its module imported on first use)."""
    if not isinstance(name, str) or name not in ENTRY_POINTS:
        raise UnknownTaskError(
            f"unknown task family {name!r}; known families: {', '.join(ENTRY_POINTS)}"
        )
    family = _LOADED.get(name)
    if family is None:
        module, attribute = ENTRY_POINTS[name].split(":")
        family = _LOADED[name] = getattr(import_module(module), attribute)
    return family


def family_of(task: str) -> TaskFamily:
    """The family of task ``task``."""
    return get_family(get_task(task).family)


class _Families(Mapping[str, "TaskFamily"]):
    """Every registered family by name, each loaded when it is looked up."""

    def __getitem__(self, name: str) -> TaskFamily:
        if name not in ENTRY_POINTS:
            raise KeyError(name)
        return get_family(name)

    def __iter__(self) -> Iterator[str]:
        return iter(ENTRY_POINTS)

    def __len__(self) -> int:
        return len(ENTRY_POINTS)


#: Every family, by name (a read-only view of the registry).
FAMILIES: Mapping[str, TaskFamily] = _Families()
