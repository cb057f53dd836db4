"""Task families as plug-ins.

A family groups the tasks that share one world, scene type, state layout rule, score
network and metrics. Every generic part of the package (``plan``, ``train``, ``evaluate``,
``figures``, the Gymnasium registration, the CLI) looks the family up in the registry
(:mod:`dualgf.registry`) instead of branching on task names::

    from dualgf.families import family_of
    family_of("tracking").name          # "navigation"
"""

from __future__ import annotations

from dualgf.registry import FAMILIES, family_of, get_family, register_family

from .base import ReferencePlan, TaskFamily

__all__ = ["FAMILIES", "ReferencePlan", "TaskFamily", "family_of", "get_family", "register_family"]
