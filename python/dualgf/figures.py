"""Figures of plans: the learned fields over a scene and the trajectory."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from dualgf.planning import PlanResult
from dualgf.plotting import draw_field, draw_scene, field_grid, save_figure
from dualgf.tasks import get_task

__all__ = ["plot_plan"]


def plot_plan(
    result: PlanResult,
    target,
    support,
    path: str | os.PathLike[str],
    *,
    episode: int = 0,
    lam: float | None = None,
) -> Path:
    """Target, support and dual fields over the episode's initial scene, the trajectory on
    the dual field, and the λ trace; written as a PNG to ``path``.

    ``lam`` mixes the dual field shown (default: the episode's mean λ).
    """
    info = get_task(result.task)
    scene = {
        "agent": result.scenes["agents"][episode],
        "goal": result.scenes["goals"][episode],
        "obstacles": result.scenes["obstacles"][episode],
    }
    states, points = field_grid(result.states[0, episode], info)
    g_tar = np.asarray(target(states), dtype=np.float64)
    g_sup = np.asarray(support(states), dtype=np.float64)
    if lam is None:
        lam = float(result.lambdas[:, episode].mean()) if result.lambdas is not None else 1.0
    g_dual = g_tar + lam * g_sup

    fig, axes = plt.subplots(1, 4, figsize=(20, 5), gridspec_kw={"width_ratios": [1, 1, 1, 1.1]})
    titles = ("target field g_tar", "support field g_sup", f"dual field g_tar + {lam:.2f}·g_sup")
    colors = ("tab:orange", "tab:green", "tab:purple")
    for ax, g, title, color in zip(axes[:3], (g_tar, g_sup, g_dual), titles, colors, strict=True):
        draw_scene(ax, scene, info, show_agent=False)
        draw_field(ax, points, g, color=color)
        ax.set_title(title)
    traj = result.positions()[:, episode]
    goals = result.goals()[:, episode]
    ax = axes[2]
    ax.plot(*traj.T, "-", color="tab:blue", lw=2)
    ax.plot(*traj[0], "o", color="tab:blue", ms=8)
    hits = traj[1:][result.collisions[:, episode] > 0]
    if len(hits):
        ax.scatter(*hits.T, s=14, c="red", zorder=6, label="collision")
        ax.legend(loc="lower right")
    if not np.allclose(goals, goals[0]):
        ax.scatter(*np.unique(goals, axis=0).T, marker="*", s=90, c="#d62728", zorder=5)
    ax = axes[3]
    if result.lambdas is not None:
        ax.plot(result.lambdas[:, episode], color="tab:purple")
    ax.plot(result.rewards[:, episode], color="tab:orange")
    ax.legend(["λ_t", "reward r_t"] if result.lambdas is not None else ["reward r_t"])
    ax.set_xlabel("step")
    outcome = (
        "success"
        if result.success[episode]
        else f"{int(result.collisions[:, episode].sum())} collisions"
    )
    ax.set_title(
        f"{result.planner} on {result.task}: return {result.returns[episode]:.1f}, {outcome}"
    )
    return save_figure(fig, path)
