"""Pictures of plans and evaluations, drawn by each task family's figures module
(``TaskFamily.figures``)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from importlib import import_module
from pathlib import Path
from types import ModuleType
from typing import Any

from dualgf.families import FAMILIES, get_family
from dualgf.planning import PlanResult

__all__ = ["make_figures", "plot_plan"]


def _figures_of(family: str) -> ModuleType:
    return import_module(get_family(family).figures)


def plot_plan(
    result: PlanResult, target: Any, support: Any, path: str | os.PathLike[str], **options: Any
) -> Path:
    """One episode of ``result`` as its family draws it (Navigation: the fields, the
    trajectory and λ; Ball Rearrangement: the initial and final scenes, the PL curve and λ),
    written as a PNG to ``path``."""
    module = _figures_of(result.task_info.family)
    return module.plot_plan(result, target, support, path, **options)


def make_figures(
    out: str | os.PathLike[str] = "out/figures",
    *,
    seed: int = 0,
    families: Sequence[str] | None = None,
) -> list[Path]:
    """Every family's pictures (or those of ``families``) into ``out``."""
    names = list(FAMILIES) if families is None else [get_family(f).name for f in families]
    return [p for name in names for p in _figures_of(name).make_figures(Path(out), seed=seed)]
