"""Pictures of Navigation and Tracking: the learned fields over a scene, trajectories of
every planner, λ traces."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from dualgf.families import family_of
from dualgf.planning import PlanResult
from dualgf.plotting import (
    draw_field,
    draw_figures,
    draw_scene,
    field_grid,
    save_figure,
    save_with_legends,
)
from dualgf.tasks import get_task

__all__ = [
    "make_figures",
    "plot_fields",
    "plot_lambda",
    "plot_plan",
    "plot_trajectories",
]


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
    free = _free_mask(scene["obstacles"], points)
    for ax, g, title, color in zip(axes[:3], (g_tar, g_sup, g_dual), titles, colors, strict=True):
        draw_scene(ax, scene, info, show_agent=False)
        draw_field(ax, points[free], g[free], color=color)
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


PLANNER_COLORS = {
    "dualgf": "tab:purple",
    "dualgf-wo-sup": "tab:orange",
    "dualgf-fixed": "tab:pink",
    "dualgf-settle": "tab:red",
    "dualgf-plus": "black",
    "dualgf-image": "tab:brown",
    "prm": "tab:blue",
    "potential-field": "tab:green",
}


def _free_mask(obstacles: np.ndarray, points: np.ndarray) -> np.ndarray:
    from dualgf import _core

    return _core.navigation.collision_free(
        np.ascontiguousarray(obstacles, dtype=np.float32),
        np.ascontiguousarray(points, dtype=np.float32),
    )


def plot_fields(
    task: str, path: str | os.PathLike[str], *, seed: int = 0, resolution: int = 25
) -> Path:
    """The target, support and dual fields of the shipped networks over one scene, arrows
    drawn only in free space with lengths proportional to the gradient norm (Fig. 3)."""
    from dualgf import _core
    from dualgf.examples import sample_initial_states
    from dualgf.planners import default_params
    from dualgf.shipped import load_shipped_fields

    info = get_task(task)
    target, support = load_shipped_fields(task)
    state = sample_initial_states(task, 1, seed=seed).states[0]
    decoded = _core.decode_states(task, state[None])
    scene = {k: decoded[k + "s"][0] for k in ("agent", "goal")}
    scene["obstacles"] = decoded["obstacles"][0]
    states, points = field_grid(state, info, resolution)
    free = _free_mask(scene["obstacles"], points)
    lam = default_params("dualgf", task).lambda0
    g_tar, g_sup = target(states), support(states)
    fields = (g_tar, g_sup, g_tar + lam * g_sup)
    titles = (
        "target gradient field",
        "support gradient field",
        f"dual gradient field (λ = {lam:g})",
    )
    colors = ("tab:orange", "tab:green", "tab:purple")
    fig, axes = plt.subplots(1, 3, figsize=(15, 5))
    for ax, g, title, color in zip(axes, fields, titles, colors, strict=True):
        draw_scene(ax, scene, info, show_agent=False)
        draw_field(ax, points[free], g[free], color=color)
        ax.set_title(title)
    return save_figure(fig, path)


def plot_image_fields(
    task: str, path: str | os.PathLike[str], *, seed: int = 0, resolution: int = 25
) -> Path:
    """App. D.4's picture of one scene as the image networks see it (the target network's,
    with the goal), and the shipped image fields' target, support and dual gradients drawn
    over it (free space only, arrow length proportional to the norm, as Fig. 3)."""
    from dualgf import _core
    from dualgf.examples import sample_initial_states
    from dualgf.planners import default_params
    from dualgf.shipped import load_shipped_fields

    from .images import VIEW_HALF_EXTENT, state_images

    info = get_task(task)
    target, support = load_shipped_fields(task, "image")
    state = sample_initial_states(task, 1, seed=seed).states[0]
    obstacles = _core.decode_states(task, state[None])["obstacles"][0]
    picture = state_images(state[None], goal=True)[0]
    states, points = field_grid(state, info, resolution)
    free = _free_mask(obstacles, points)
    lam = default_params("dualgf-image", task).lambda0
    g_tar, g_sup = target(states), support(states)
    panels = (
        (None, "the picture the target network reads (64 × 64)", None),
        (g_tar, "target gradient field", "tab:orange"),
        (g_sup, "support gradient field", "tab:green"),
        (g_tar + lam * g_sup, f"dual gradient field (λ = {lam:g})", "tab:purple"),
    )
    extent = (-VIEW_HALF_EXTENT, VIEW_HALF_EXTENT, -VIEW_HALF_EXTENT, VIEW_HALF_EXTENT)
    fig, axes = plt.subplots(1, 4, figsize=(20, 5))
    for ax, (g, title, color) in zip(axes, panels, strict=True):
        ax.imshow(picture, extent=extent, interpolation="nearest")
        if g is not None:
            draw_field(ax, points[free], g[free], color=color)
        ax.set_title(title)
        ax.set_xlim(extent[:2])
        ax.set_ylim(extent[2:])
        ax.set_aspect("equal")
    return save_figure(fig, path)


def plot_trajectories(
    task: str, path: str | os.PathLike[str], *, seed: int = 0, episodes: int = 3
) -> Path:
    """Every planner's trajectory on the same ``episodes`` initial scenes."""
    from dualgf.planners import LEARNED_PLANNERS
    from dualgf.planning import plan

    info = get_task(task)
    # DualGF+'s ablations have their own picture (the stalled episode), the learned
    # baselines their learning curves (docs/learned-curves.png).
    planners = [
        p
        for p in family_of(task).planners
        if not p.startswith(("dualgf-plus-no", "dualgf-image-")) and p not in LEARNED_PLANNERS
    ]
    results = {p: plan(task, planner=p, num_episodes=episodes, seed=seed) for p in planners}
    fig, axes = plt.subplots(1, episodes, figsize=(5 * episodes, 5.4), squeeze=False)
    first = next(iter(results.values()))
    for i, ax in enumerate(axes[0]):
        scene = {
            "agent": first.scenes["agents"][i],
            "goal": first.scenes["goals"][i],
            "obstacles": first.scenes["obstacles"][i],
        }
        draw_scene(ax, scene, info)
        for name, r in results.items():
            traj = r.positions()[:, i]
            mark = "" if r.success[i] else " ✗"
            ax.plot(*traj.T, "-", color=PLANNER_COLORS[name], lw=1.6, label=f"{name}{mark}")
        if task == "tracking":
            goals = np.unique(results["dualgf"].goals()[:, i], axis=0)
            ax.scatter(*goals.T, marker="*", s=60, c="#d62728", zorder=5)
        ax.set_title(f"{task}, episode seed {seed + i}")
        ax.legend(loc="lower left", fontsize=7)
    return save_figure(fig, path)


def plot_lambda(path: str | os.PathLike[str], *, seed: int = 0, episodes: int = 20) -> Path:
    """λ_t of DualGF over episodes of every task (mean and a few single episodes)."""
    from dualgf.planning import plan
    from dualgf.tasks import tasks_of

    tasks = tasks_of("navigation")

    fig, axes = plt.subplots(1, len(tasks), figsize=(5 * len(tasks), 4), squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=True):
        r = plan(task, num_episodes=episodes, seed=seed)
        for i in range(min(5, episodes)):
            ax.plot(r.lambdas[:, i], color="tab:purple", alpha=0.3, lw=1)
        ax.plot(r.lambdas.mean(axis=1), color="tab:purple", lw=2.5, label=f"mean of {episodes}")
        ax.set_title(f"λ_t of DualGF, {task}")
    return save_with_legends(fig, axes[0], path, "step")


def plot_stall_escape(
    path: str | os.PathLike[str],
    *,
    task: str = "navigation-dynamic",
    seed: int = 0,
    episodes: int = 100,
) -> Path:
    """The first episode (of ``episodes`` from ``seed``) in which DualGF-settle stalls
    (collision-free, not at the goal) and DualGF+ reaches the goal, both on one picture;
    DualGF+'s follower steps are marked."""
    from dualgf.families.navigation import REACH_RADIUS_M
    from dualgf.planning import plan

    info = get_task(task)
    runs = {
        p: plan(task, planner=p, num_episodes=episodes, seed=seed)
        for p in ("dualgf-settle", "dualgf-plus")
    }

    def at_goal(r: PlanResult) -> np.ndarray:
        return np.linalg.norm(r.positions()[-1] - r.goals()[-1], axis=-1) <= REACH_RADIUS_M

    dual, plus = runs["dualgf-settle"], runs["dualgf-plus"]
    chosen = np.flatnonzero(dual.success & ~at_goal(dual) & plus.success & at_goal(plus))
    i = int(chosen[0]) if chosen.size else 0
    fig, ax = plt.subplots(figsize=(5.5, 5.8))
    draw_scene(ax, family_of(task).one_scene(dual.scenes, i), info)
    for name, r in runs.items():
        ax.plot(
            *r.positions()[:, i].T, "-", color=PLANNER_COLORS.get(name, "gray"), lw=1.6, label=name
        )
    # Mode flags of `dualgf_core::dualgf_plus::mode`: FOLLOW = 4, HEADING = 16 (with FOLLOW).
    modes = plus.info["modes"][:, i]
    heading = (modes & 16) > 0
    follow = ((modes & 4) > 0) & ~heading
    ax.scatter(
        *plus.positions()[1:][follow, i].T, s=9, c="tab:orange", zorder=4, label="DualGF+ following"
    )
    if heading.any():
        ax.scatter(
            *plus.positions()[1:][heading, i].T,
            s=9,
            c="tab:green",
            zorder=4,
            label="DualGF+ holding a heading (circling escape)",
        )
    ax.set_title(f"{task}, episode seed {seed + i}: DualGF stalls, DualGF+ goes round")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.01), ncol=3, fontsize=7)
    return save_figure(fig, path)


def make_figures(out: str | os.PathLike[str] = "out/figures", *, seed: int = 0) -> list[Path]:
    """Fields and trajectories for every Navigation task, the λ traces, and a stalled
    episode under DualGF+."""
    per_task = [
        ("fields", plot_fields),
        ("image-fields", plot_image_fields),
        ("trajectories", plot_trajectories),
    ]
    once = [("lambda", plot_lambda), ("stall-escape", plot_stall_escape)]
    return draw_figures(out, "navigation", seed, per_task, once)
