"""Pictures of Ball Rearrangement: snapshots (the paper's Fig. 7), PL curves (Fig. 5),
DualGF against fixed λ over λ_0 (Fig. 6) and DualGF against Heuristic(SAC) (Fig. 18).

Learned baselines are drawn where their policy ships (:func:`dualgf.planning.runnable_planners`).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from dualgf.families import get_family
from dualgf.planning import PlanResult, plan
from dualgf.plotting import draw_figures, save_figure, save_with_legends
from dualgf.shipped import runnable_planners
from dualgf.tasks import get_task

__all__ = [
    "make_figures",
    "plot_ball_plan",
    "plot_heuristic_comparison",
    "plot_lambda_sweep",
    "plot_pl_curves",
    "plot_plan",
    "plot_snapshots",
]

BALLS = get_family("balls")


def plot_snapshots(
    task: str, path: str | os.PathLike[str], *, seed: int = 0, episodes: int = 3
) -> Path:
    """Initial and final states of DualGF and TarGF(ORCA) on the same episodes (Fig. 7)."""
    info = get_task(task)
    shown = ("dualgf", "targf-orca", "dualgf-wo-sup")
    results = {p: plan(task, planner=p, num_episodes=episodes, seed=seed) for p in shown}
    fig, axes = plt.subplots(
        episodes, 1 + len(shown), figsize=(3.2 * (1 + len(shown)), 3.2 * episodes), squeeze=False
    )
    for i in range(episodes):
        first = results["dualgf"]
        start = BALLS.one_scene(_scenes(task, first.states[0]), i)
        BALLS.draw_scene(axes[i, 0], start, info)
        axes[i, 0].set_title(f"initial, seed {seed + i}")
        for ax, planner in zip(axes[i, 1:], shown, strict=True):
            r = results[planner]
            BALLS.draw_scene(ax, BALLS.one_scene(_scenes(task, r.states[-1]), i), info)
            hits = int(r.collisions[:, i].sum())
            ax.set_title(f"{planner}: {hits} collisions")
    return save_figure(fig, path)


def plot_ball_plan(result: PlanResult, path: str | os.PathLike[str], *, episode: int = 0) -> Path:
    """One episode: initial and final scenes, the log PL curve and λ (a PNG at ``path``)."""
    info = result.task_info
    fig, axes = plt.subplots(1, 4, figsize=(17, 4))
    BALLS.draw_scene(
        axes[0], BALLS.one_scene(_scenes(result.task, result.states[0]), episode), info
    )
    axes[0].set_title("initial")
    final = BALLS.one_scene(_scenes(result.task, result.states[-1]), episode)
    BALLS.draw_scene(axes[1], final, info)
    hits = int(result.collisions[:, episode].sum())
    axes[1].set_title(f"{result.planner}, final ({hits} collisions)")
    axes[2].plot(np.log(BALLS.likelihoods(result)[:, episode] + 1e-300))
    axes[2].set_title(f"{result.task}: log PL")
    axes[2].set_xlabel("step")
    if result.lambdas is not None:
        axes[3].plot(result.lambdas[:, episode], color="tab:purple")
    axes[3].set_title("λ_t")
    axes[3].set_xlabel("step")
    return save_figure(fig, path)


def _scenes(task: str, states: np.ndarray) -> dict[str, np.ndarray]:
    from dualgf import _core

    return _core.decode_states(task, np.ascontiguousarray(states))


def plot_pl_curves(
    task: str, path: str | os.PathLike[str], *, seed: int = 0, episodes: int = 20
) -> Path:
    """Mean log pseudo-likelihood over time and cumulative collisions of every ball planner
    on the same episodes (Fig. 5)."""
    fig, (ax_pl, ax_col) = plt.subplots(1, 2, figsize=(11, 4))
    for planner in runnable_planners(task):
        r = plan(task, planner=planner, num_episodes=episodes, seed=seed)
        log_pl = np.log(BALLS.likelihoods(r) + 1e-300)
        ax_pl.plot(log_pl.mean(axis=1), label=planner)
        ax_col.plot(np.cumsum(r.collisions.mean(axis=1)), label=planner)
    ax_pl.set_title(f"{task}: mean log PL over {episodes} episodes")
    ax_col.set_title("cumulative collisions per episode")
    return save_with_legends(fig, (ax_pl, ax_col), path, "step")


def plot_lambda_sweep(
    path: str | os.PathLike[str],
    *,
    task: str = "clustering",
    lambdas: Sequence[float] = (0.5, 1.0, 2.0, 4.0, 8.0),
    seed: int = 0,
    episodes: int = 20,
) -> Path:
    """Final log PL and ACN of adaptive and fixed λ over λ_0 (Fig. 6)."""
    base = BALLS.default_params("dualgf", task)
    rows = {"adaptive": [], "fixed": []}
    for lam in lambdas:
        for rule in rows:
            params = replace(base, lambda0=lam, rule=rule)
            planner = "dualgf" if rule == "adaptive" else "dualgf-fixed"
            s = plan(
                task, planner=planner, params=params, num_episodes=episodes, seed=seed
            ).summary()
            rows[rule].append((s["log_pl_final"], s["acn"]))
    fig, (ax_pl, ax_acn) = plt.subplots(1, 2, figsize=(11, 4))
    for rule, values in rows.items():
        pl, acn = np.array(values).T
        ax_pl.plot(lambdas, pl, marker="o", label=rule)
        ax_acn.plot(lambdas, acn, marker="o", label=rule)
    ax_pl.set_title(f"{task}: final mean log PL")
    ax_acn.set_title("ACN")
    for ax in (ax_pl, ax_acn):
        ax.set_xscale("log", base=2)
    return save_with_legends(fig, (ax_pl, ax_acn), path, "λ_0")


def plot_heuristic_comparison(
    path: str | os.PathLike[str],
    *,
    task: str = "circling",
    seed: int = 0,
    episodes: int = 100,
    planners: Sequence[str] = ("dualgf", "heuristic-sac", "targf-sac"),
) -> Path:
    """PL over time and CS of DualGF and the SAC agents on the same episodes (Fig. 18:
    Heuristic(SAC) is SAC on the task's hand-made pseudo-likelihood); planners whose
    policy does not ship are left out."""
    shown = [p for p in planners if p in runnable_planners(task)]
    fig, (ax_pl, ax_cs) = plt.subplots(1, 2, figsize=(11, 4))
    coverage = []
    for planner in shown:
        r = plan(task, planner=planner, num_episodes=episodes, seed=seed)
        pl = BALLS.likelihoods(r)
        mean, std = pl.mean(axis=1), pl.std(axis=1)
        steps = np.arange(len(mean))
        ax_pl.plot(steps, mean, label=planner)
        ax_pl.fill_between(steps, mean - std, mean + std, alpha=0.15)
        coverage.append(BALLS.summarize(r)["cs"])
    ax_pl.set_title(f"{task}: PL over {episodes} episodes (mean ± std)")
    ax_pl.set_xlabel("step")
    ax_pl.legend()
    ax_cs.bar(shown, coverage, color="tab:gray")
    ax_cs.set_title("CS of the final states (lower is better)")
    return save_figure(fig, path)


def plot_plan(
    result: PlanResult, target: Any, support: Any, path: str | os.PathLike[str], **options: Any
) -> Path:
    """The family's ``plot_plan``: :func:`plot_ball_plan` (the fields are not drawn: they
    live in 42 dimensions)."""
    return plot_ball_plan(result, path, **options)


def make_figures(out: str | os.PathLike[str] = "out/figures", *, seed: int = 0) -> list[Path]:
    """Every ball picture into ``out``."""
    once = [("lambda-sweep-clustering", plot_lambda_sweep)]
    if "heuristic-sac" in runnable_planners("circling"):
        once.append(("heuristic-sac-circling", plot_heuristic_comparison))
    per_task = [("snapshots", plot_snapshots), ("pl", plot_pl_curves)]
    return draw_figures(out, "balls", seed, per_task, once)
