"""User scenes for Navigation and Tracking: box obstacles, a start and a goal, in metres."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from dualgf._validation import as_float32
from dualgf.errors import InvalidInputError

__all__ = ["Box", "Scene"]


@dataclass(frozen=True)
class Box:
    """A square box obstacle: centre ``(x, y)`` and ``side`` in metres, ``yaw`` in radians."""

    x: float
    y: float
    yaw: float
    side: float


@dataclass(frozen=True)
class Scene:
    """A Navigation / Tracking scene: obstacles, the agent's start and the goal (metres).

    The arena is the task's (``get_task(name).config``): the agent centre must stay within
    ``±position_scale`` and clear of every box; boxes take sides in the task's range.
    """

    obstacles: tuple[Box, ...]
    start: tuple[float, float]
    goal: tuple[float, float]

    @classmethod
    def from_mapping(cls, scene: Mapping[str, object]) -> Scene:
        """From ``{"agent" | "start": (2,), "goal": (2,), "obstacles": (n, 4)}`` arrays."""
        start = scene.get("start", scene.get("agent"))
        if start is None or "goal" not in scene or "obstacles" not in scene:
            raise InvalidInputError(
                "a scene needs 'start' (or 'agent'), 'goal' and 'obstacles' (n, 4) rows "
                "[x, y, yaw, side], in metres"
            )
        boxes = as_float32(scene["obstacles"], "obstacles", (None, 4))
        s = as_float32(start, "start", (2,))
        g = as_float32(scene["goal"], "goal", (2,))
        return cls(
            obstacles=tuple(Box(*map(float, row)) for row in boxes),
            start=(float(s[0]), float(s[1])),
            goal=(float(g[0]), float(g[1])),
        )

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(start (2,), goal (2,), obstacles (n, 4))`` float32 arrays, validated."""
        rows = [[b.x, b.y, b.yaw, b.side] for b in self.obstacles]
        obstacles = as_float32(
            np.array(rows, dtype=np.float64).reshape(-1, 4), "obstacles", (None, 4)
        )
        return (
            as_float32(self.start, "start", (2,)),
            as_float32(self.goal, "goal", (2,)),
            obstacles,
        )


def stack_scenes(scenes: Sequence[Scene]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Batched ``(starts (B, 2), goals (B, 2), obstacles (B, n, 4))``."""
    parts = [s.arrays() for s in scenes]
    counts = {p[2].shape[0] for p in parts}
    if len(counts) != 1:
        raise InvalidInputError(
            f"all scenes of a batch need the same number of boxes, got {sorted(counts)}"
        )
    return tuple(np.ascontiguousarray(np.stack(x)) for x in zip(*parts, strict=True))  # type: ignore[return-value]
