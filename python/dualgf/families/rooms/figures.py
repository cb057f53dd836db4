"""Pictures of Room Rearrangement: generated rooms drawn from above."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Polygon, Rectangle

from dualgf.families.rooms.dataset import LABELS, RoomSet, load_room_set
from dualgf.plotting import save_figure

__all__ = ["draw_room", "plot_rooms"]

#: One colour per class (tab10, in :data:`LABELS` order).
_COLOURS = plt.get_cmap("tab10").colors


def draw_room(ax: plt.Axes, rooms: RoomSet, index: int) -> None:
    """Draws room ``index`` of ``rooms``: its walls, each object as its box with a tick on
    its front edge, coloured by class."""
    hw, hd = rooms.half_extents[index]
    ax.add_patch(Rectangle((-hw, -hd), 2 * hw, 2 * hd, fill=False, lw=1.5, color="k"))
    for j in range(rooms.counts[index]):
        (x, y, yaw), (w, d) = rooms.poses[index, j], rooms.sizes[index, j]
        c, s = np.cos(yaw), np.sin(yaw)
        local = np.array([[-w, -d], [w, -d], [w, d], [-w, d]]) / 2
        corners = local @ np.array([[c, s], [-s, c]]) + (x, y)
        colour = _COLOURS[rooms.labels[index, j]]
        ax.add_patch(Polygon(corners, closed=True, fc=colour, ec="k", lw=0.5, alpha=0.8))
        front = corners[2:] * 0.8 + np.array([x, y]) * 0.2
        ax.plot(front[:, 0], front[:, 1], color="k", lw=1)
    ax.set_xlim(-2.9, 2.9)
    ax.set_ylim(-2.9, 2.9)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(f"room {index} ({'test' if rooms.test[index] else 'train'})", fontsize=8)


def plot_rooms(path: str | os.PathLike[str], *, seed: int = 0, rooms: int = 16) -> Path:
    """The first ``rooms`` rooms of the set of ``seed`` on a grid, with the class legend."""
    room_set = load_room_set(seed)
    cols = int(np.ceil(np.sqrt(rooms)))
    rows = int(np.ceil(rooms / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(2.2 * cols, 2.2 * rows + 0.6))
    for k, ax in enumerate(np.ravel(axes)):
        if k < rooms:
            draw_room(ax, room_set, k)
        else:
            ax.axis("off")
    handles = [Rectangle((0, 0), 1, 1, fc=_COLOURS[i], ec="k") for i in range(len(LABELS))]
    used = sorted({int(v) for v in room_set.labels[:rooms].ravel() if v >= 0})
    fig.legend(
        [handles[i] for i in used],
        [LABELS[i] for i in used],
        loc="lower center",
        ncol=len(used),
        fontsize=8,
        frameon=False,
    )
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return save_figure(fig, path)
