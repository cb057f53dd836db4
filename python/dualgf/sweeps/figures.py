"""A sweep's figure: each of its metrics against the grid's first setting, one line per value
of the second (the form of the paper's Figs. 6-13)."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib.pyplot as plt
from matplotlib.ticker import NullFormatter

from dualgf.plotting import save_figure  # selects matplotlib's Agg backend

from .runner import SweepReport

__all__ = ["plot_sweep"]


def plot_sweep(report: SweepReport, path: str | os.PathLike[str]) -> Path:
    """Draws ``report``'s finished trials: a panel per metric of the spec (every numeric
    metric if it names none), the first grid setting on the x axis (logarithmic when its
    values span more than a decade), a line per value of the second."""
    spec = report.spec
    keys = list(spec.grid)
    x_key = keys[0]
    series_key = keys[1] if len(keys) > 1 else None
    done = [r for r in report.records if r.status == "ok"]
    metrics = list(spec.metrics) or sorted(
        k for k in (done[0].metrics if done else {}) if not k.endswith("seconds")
    )
    fig, axes = plt.subplots(1, len(metrics), figsize=(4.5 * len(metrics), 3.8), squeeze=False)
    values = sorted(spec.grid[x_key], key=lambda v: (isinstance(v, str), v))
    numeric = all(isinstance(v, int | float) for v in values)
    for ax, metric in zip(axes[0], metrics, strict=True):
        for series in spec.grid[series_key] if series_key else (None,):
            points = [
                (r.settings[x_key], r.metrics.get(metric))
                for r in done
                if series_key is None or r.settings[series_key] == series
            ]
            points = sorted((x, y) for x, y in points if y is not None)
            if not points:
                continue
            xs, ys = zip(*points, strict=True)
            label = None if series_key is None else f"{series_key} = {series}"
            ax.plot(xs if numeric else [str(x) for x in xs], ys, "o-", label=label)
        if numeric and min(values) > 0 and max(values) / min(values) > 10:
            ax.set_xscale("log")
            ax.xaxis.set_minor_formatter(NullFormatter())
            ax.set_xticks(values, [f"{v:g}" for v in values])
        ax.set_xlabel(x_key)
        ax.set_title(metric)
        if series_key is not None:
            ax.legend(fontsize=7)
    fig.suptitle(f"{spec.name} ({spec.task})")
    return save_figure(fig, path)
