"""Pictures of scenes, examples and trajectories (matplotlib, no display needed)."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Circle, Polygon, Rectangle

from dualgf._files import atomic_output
from dualgf.registry import get_family
from dualgf.tasks import TaskInfo

__all__ = ["draw_field", "draw_scene", "field_grid", "render_scene_rgb", "save_figure"]

OBSTACLE_COLOR = "#5a6270"
GOAL_COLOR = "#d62728"
AGENT_COLOR = "#1f77b4"


def _box_corners(x: float, y: float, yaw: float, side: float) -> np.ndarray:
    half = side / 2.0
    local = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    c, s = np.cos(yaw), np.sin(yaw)
    return local @ np.array([[c, s], [-s, c]]) + np.array([x, y])


def draw_scene(
    ax: Axes,
    scene: Mapping[str, np.ndarray],
    info: TaskInfo,
    *,
    show_agent: bool = True,
    show_goal: bool = True,
) -> None:
    """Draws the arena, the boxes, the goal and the agent disc of a scene (metres)."""
    half = info.config["arena_half_extent"]
    ax.add_patch(Rectangle((-half, -half), 2 * half, 2 * half, fill=False, lw=2, color="k"))
    for x, y, yaw, side in np.asarray(scene["obstacles"]):
        ax.add_patch(Polygon(_box_corners(x, y, yaw, side), closed=True, color=OBSTACLE_COLOR))
    if show_goal:
        gx, gy = scene["goal"]
        ax.plot(gx, gy, marker="*", ms=14, color=GOAL_COLOR, mec="k", zorder=5)
    if show_agent:
        ax.add_patch(
            Circle(tuple(scene["agent"]), info.config["agent_radius"], color=AGENT_COLOR, zorder=4)
        )
    margin = 0.01
    ax.set_xlim(-half - margin, half + margin)
    ax.set_ylim(-half - margin, half + margin)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def render_scene_rgb(
    scene: Mapping[str, np.ndarray], info: TaskInfo, size: int = 256
) -> np.ndarray:
    """The scene (as its family's ``one_scene`` gives it) as an ``(size, size, 3)`` uint8
    image."""
    fig = plt.figure(figsize=(size / 100, size / 100), dpi=100)
    ax = fig.add_axes((0, 0, 1, 1))
    get_family(info.family).draw_scene(ax, scene, info)
    fig.canvas.draw()
    image = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return image


def save_figure(fig: plt.Figure, path: str | os.PathLike[str]) -> Path:
    """Saves ``fig`` as a PNG (creating the folder) and closes it."""
    path = Path(path)
    try:
        with atomic_output(path) as tmp:
            fig.savefig(tmp, dpi=120, bbox_inches="tight")
    finally:
        plt.close(fig)
    return path


def save_with_legends(
    fig: plt.Figure, axes: Iterable[plt.Axes], path: str | os.PathLike[str], xlabel: str
) -> Path:
    """Labels the x axis of each of ``axes``, draws their legends, then :func:`save_figure`."""
    for ax in axes:
        ax.set_xlabel(xlabel)
        ax.legend()
    return save_figure(fig, path)


def draw_figures(
    out: str | os.PathLike[str],
    family: str,
    seed: int,
    per_task: Sequence[tuple[str, Callable[..., Path]]],
    once: Sequence[tuple[str, Callable[..., Path]]] = (),
) -> list[Path]:
    """A family's pictures into folder ``out``: ``NAME-TASK.png`` from ``draw(task, path,
    seed=seed)`` for each ``(NAME, draw)`` of ``per_task`` and each task of ``family``, then
    ``NAME.png`` from ``draw(path, seed=seed)`` for each of ``once``."""
    from dualgf.tasks import tasks_of

    out = Path(out)
    paths = [
        draw(task, out / f"{name}-{task}.png", seed=seed)
        for task in tasks_of(family)
        for name, draw in per_task
    ]
    return paths + [draw(out / f"{name}.png", seed=seed) for name, draw in once]


def field_grid(
    condition_state: np.ndarray, info: TaskInfo, resolution: int = 25
) -> tuple[np.ndarray, np.ndarray]:
    """States on a ``resolution²`` grid of agent positions with one condition (goal and
    obstacles from ``condition_state``), and the grid points in metres."""
    axis = np.linspace(-1.0, 1.0, resolution, dtype=np.float32)
    xx, yy = np.meshgrid(axis, axis)
    states = np.repeat(condition_state[None].astype(np.float32), resolution * resolution, axis=0)
    states[:, 0] = xx.ravel()
    states[:, 1] = yy.ravel()
    return np.ascontiguousarray(states), np.stack([xx.ravel(), yy.ravel()], 1) * info.position_scale


def draw_field(
    ax: Axes, points: np.ndarray, vectors: np.ndarray, *, color: str, scale: float | None = None
) -> float:
    """A quiver of ``vectors`` at ``points`` (metres) with arrow length proportional to the
    gradient norm, as in the paper's Fig. 3. Returns the scale used (for shared scales)."""
    norms = np.linalg.norm(vectors, axis=1)
    if scale is None:
        scale = float(np.percentile(norms, 95)) / 0.012 if norms.size else 1.0
        scale = scale or 1.0
    ax.quiver(
        points[:, 0],
        points[:, 1],
        vectors[:, 0],
        vectors[:, 1],
        color=color,
        angles="xy",
        scale_units="xy",
        scale=scale,
        width=0.004,
    )
    return scale
