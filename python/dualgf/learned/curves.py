"""Learning curves of several runs in one picture (the paper's Fig. 5 for Navigation)."""

from __future__ import annotations

import csv
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from dualgf._files import atomic_output

__all__ = ["plot_learning_curves", "read_curve"]


def read_curve(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """A run's ``curve.csv`` as columns (missing values are NaN)."""
    with Path(path).open() as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return {}
    return {
        key: np.array(
            [float(r[key]) if r[key] not in ("", "None") else np.nan for r in rows], dtype=float
        )
        for key in rows[0]
    }


def plot_learning_curves(
    runs: dict[str, dict[str, str | os.PathLike[str]]],
    out: str | os.PathLike[str],
    metrics: Sequence[tuple[str, str]] = (
        ("trs", "TRS"),
        ("sr", "SR"),
        ("sr_reached", "SR ∧ reached"),
    ),
) -> Path:
    """``runs[task][method]`` is a ``curve.csv``; one row of panels per task."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = list(runs)
    fig, axes = plt.subplots(
        len(tasks), len(metrics), figsize=(3.6 * len(metrics), 2.6 * len(tasks)), squeeze=False
    )
    for row, task in zip(axes, tasks, strict=True):
        for method, path in runs[task].items():
            curve = read_curve(path)
            if not curve:
                continue
            for ax, (key, _) in zip(row, metrics, strict=True):
                ax.plot(curve["steps"] / 1e3, curve[key], marker="o", markersize=2, label=method)
        for ax, (_, title) in zip(row, metrics, strict=True):
            ax.set_title(f"{task}: {title}", fontsize=9)
            ax.set_xlabel("environment steps (thousands)", fontsize=8)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    out = Path(out)
    try:
        with atomic_output(out) as tmp:
            fig.savefig(tmp, dpi=100)
    finally:
        plt.close(fig)
    return out
