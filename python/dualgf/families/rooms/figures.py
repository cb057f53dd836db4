"""Pictures of Room Rearrangement: generated rooms, and rooms before and after planning
(Fig. 4's room panel), drawn from above."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Rectangle

from dualgf import _core
from dualgf.families.rooms.dataset import LABELS, load_room_set
from dualgf.planning import PlanResult, plan
from dualgf.plotting import draw_figures, save_figure
from dualgf.registry import get_family
from dualgf.tasks import get_task

__all__ = ["make_figures", "plot_plan", "plot_room_plan", "plot_rooms", "plot_snapshots"]

ROOMS = get_family("rooms")
#: One colour per class (tab10, in :data:`LABELS` order, as ``RoomFamily.draw_scene``).
_COLOURS = plt.get_cmap("tab10").colors


def _one(scenes: dict[str, np.ndarray], i: int) -> dict[str, np.ndarray]:
    return {k: v[i] for k, v in scenes.items()}


def _legend(fig: plt.Figure, labels: np.ndarray) -> None:
    used = sorted({int(v) for v in np.ravel(labels) if v >= 0})
    handles = [Rectangle((0, 0), 1, 1, fc=_COLOURS[i], ec="k") for i in used]
    fig.legend(
        handles,
        [LABELS[i] for i in used],
        loc="lower center",
        ncol=len(used),
        fontsize=8,
        frameon=False,
    )


def plot_rooms(path: str | os.PathLike[str], *, seed: int = 0, rooms: int = 16) -> Path:
    """The first ``rooms`` rooms of the set of ``seed`` on a grid, with the class legend."""
    room_set = load_room_set(seed)
    info = get_task("room")
    scenes = room_set.scenes(slice(0, rooms))
    cols = int(np.ceil(np.sqrt(rooms)))
    rows = int(np.ceil(rooms / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(2.2 * cols, 2.2 * rows + 0.6))
    for k, ax in enumerate(np.ravel(axes)):
        if k < rooms:
            ROOMS.draw_scene(ax, _one(scenes, k), info)
            ax.set_title(f"room {k} ({'test' if room_set.test[k] else 'train'})", fontsize=8)
        else:
            ax.axis("off")
    _legend(fig, scenes["labels"])
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return save_figure(fig, path)


def plot_snapshots(
    task: str, path: str | os.PathLike[str], *, seed: int = 0, episodes: int = 4
) -> Path:
    """Fig. 4's room panel: for ``episodes`` test starts of different rooms (episode
    ``9 i`` of a batch from ``seed``: room ``i`` in view ``i`` when ``seed`` is 0), the
    shuffled room, the rooms DualGF and DualGF wo Sup leave after an episode (with their
    collisions in both readings: touching pairs per step summed / contact events) and the room
    as generated (the view it was shuffled from)."""
    info = get_task(task)
    shown = ("dualgf", "dualgf-wo-sup")
    rows = [9 * i for i in range(episodes)]
    batch = rows[-1] + 1
    results = {p: plan(task, planner=p, num_episodes=batch, seed=seed) for p in shown}
    views = _core.rooms.test_views()
    truth = _core.decode_states(task, views[[(seed + b) % len(views) for b in rows]])
    columns = 2 + len(shown)
    fig, axes = plt.subplots(
        episodes, columns, figsize=(2.6 * columns, 2.6 * episodes + 0.5), squeeze=False
    )
    first = _core.decode_states(task, np.ascontiguousarray(results["dualgf"].states[0]))
    for i, b in enumerate(rows):
        ROOMS.draw_scene(axes[i, 0], _one(first, b), info)
        axes[i, 0].set_title(f"shuffled start (seed {seed + b})", fontsize=8)
        for ax, planner in zip(axes[i, 1:-1], shown, strict=True):
            r = results[planner]
            final = _core.decode_states(task, np.ascontiguousarray(r.states[-1]))
            ROOMS.draw_scene(ax, _one(final, b), info)
            hits, events = int(r.collisions[:, b].sum()), int(r.contact_events[:, b].sum())
            ax.set_title(f"{planner}: {hits} / {events} collisions", fontsize=8)
        ROOMS.draw_scene(axes[i, -1], _one(truth, i), info)
        axes[i, -1].set_title("as generated", fontsize=8)
    _legend(fig, first["labels"][rows])
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    return save_figure(fig, path)


def plot_room_plan(result: PlanResult, path: str | os.PathLike[str], *, episode: int = 0) -> Path:
    """One episode: the start, the end and λ_t (a PNG at ``path``)."""
    info = result.task_info
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.8))
    for ax, t, title in ((axes[0], 0, "start"), (axes[1], -1, f"{result.planner}, end")):
        scenes = _core.decode_states(result.task, np.ascontiguousarray(result.states[t]))
        ROOMS.draw_scene(ax, _one(scenes, episode), info)
        ax.set_title(title)
    hits = int(result.collisions[:, episode].sum())
    axes[1].set_title(f"{result.planner}, end ({hits} collisions)")
    if result.lambdas is not None:
        axes[2].plot(result.lambdas[:, episode], color="tab:purple")
    axes[2].set_title("λ_t")
    axes[2].set_xlabel("step")
    return save_figure(fig, path)


def plot_plan(
    result: PlanResult, target: Any, support: Any, path: str | os.PathLike[str], **options: Any
) -> Path:
    """The family's ``plot_plan``: :func:`plot_room_plan` (the fields, in 59 dimensions, are
    not drawn)."""
    return plot_room_plan(result, path, **options)


def make_figures(out: str | os.PathLike[str] = "out/figures", *, seed: int = 0) -> list[Path]:
    """Every room picture into ``out``."""
    return draw_figures(
        out, "rooms", seed, [("snapshots", plot_snapshots)], [("rooms-generated", plot_rooms)]
    )
