"""Task families as registered objects.

A family groups the tasks that share one world, scene type, state layout rule, score
network and metrics. Every generic part of the package (``plan``, ``train``, ``evaluate``,
``figures``, the Gymnasium registration, the CLI) looks the family up here instead of
branching on task names::

    from dualgf.families import family_of
    family_of("tracking").name          # "navigation"
"""

from __future__ import annotations

from dualgf.errors import UnknownTaskError
from dualgf.tasks import get_task

from .balls import BALLS
from .base import TaskFamily
from .navigation import NAVIGATION

__all__ = ["FAMILIES", "TaskFamily", "family_of", "get_family"]

#: Every family, by name (the one table new families are added to).
FAMILIES: dict[str, TaskFamily] = {family.name: family for family in (NAVIGATION, BALLS)}


def get_family(name: str) -> TaskFamily:
    """The family called ``name``."""
    try:
        return FAMILIES[name]
    except (KeyError, TypeError):
        raise UnknownTaskError(
            f"unknown task family {name!r}; known families: {', '.join(FAMILIES)}"
        ) from None


def family_of(task: str) -> TaskFamily:
    """The family of task ``task``."""
    return get_family(get_task(task).family)
