"""Pictures of plans and evaluations, drawn by each task family."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from dualgf.families import FAMILIES, get_family
from dualgf.planning import PlanResult

__all__ = ["make_figures", "plot_plan"]


def plot_plan(
    result: PlanResult, target: Any, support: Any, path: str | os.PathLike[str], **options: Any
) -> Path:
    """One episode of ``result`` as its family draws it (Navigation: the fields, the
    trajectory and λ; Ball Rearrangement: the initial and final scenes, the PL curve and λ),
    written as a PNG to ``path``."""
    return get_family(result.task_info.family).plot_plan(result, target, support, path, **options)


def make_figures(out: str | os.PathLike[str] = "out/figures", *, seed: int = 0) -> list[Path]:
    """Every family's pictures into ``out``."""
    return [p for family in FAMILIES.values() for p in family.make_figures(Path(out), seed)]
