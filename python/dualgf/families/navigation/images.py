"""Pictures of Navigation scenes (App. D.4): the ``64 × 64 × 3`` images image fields read.

The core rasterises them from a scene's parameters (``dualgf_sim::navigation::render``):
a white floor 60 pixels across (4.2 mm a pixel) framed by 2 pixels of dark-grey wall, blue
boxes, and in the target field's picture a green disc of the agent's radius at the goal. The
fields' pictures never show the agent, so a picture changes only when the scene does (per
episode; in Tracking when the goal is re-drawn). The Gymnasium picture
(``render_mode="rgb_array"``) is the same with the agent as an orange disc.

    image = scene_image(scene)                    # (64, 64, 3) uint8, goal and agent
    images = state_images(states, goal=True)      # (B, 64, 64, 3) from normalised states
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from dualgf import _core
from dualgf._validation import as_float32
from dualgf.errors import DTypeError, NonFiniteError, ShapeError

__all__ = [
    "IMAGE_CHANNELS",
    "IMAGE_SIZE",
    "VIEW_HALF_EXTENT",
    "check_images",
    "picture_clearances",
    "scene_image",
    "state_images",
]

#: Side of a picture in pixels and half the side it covers in metres (the core's).
IMAGE_SIZE, VIEW_HALF_EXTENT = _core.navigation.image_view()
#: Channels of a picture (RGB; App. D.4).
IMAGE_CHANNELS = 3


def state_images(states: np.ndarray, goal: bool) -> np.ndarray:
    """``(B, 64, 64, 3)`` uint8: the pictures of the scenes of Navigation states ``(B, 24)``
    (normalised), with the goal if ``goal`` (the target field's picture), without the
    agent."""
    return _core.navigation.render_states(states, bool(goal))


def picture_clearances(pictures: np.ndarray) -> np.ndarray:
    """``(U, 64, 64)`` float32: per pixel of pictures ``(U, 64, 64, 3)`` uint8, the distance
    in metres to the nearest pixel that is not floor (a wall, a box; the goal where drawn),
    less half a pixel: the free space's boundary read off the picture (the core's exact
    distance transform)."""
    return _core.navigation.picture_clearances(np.ascontiguousarray(pictures))


def scene_image(scene: Mapping[str, Any], *, goal: bool = True, agent: bool = True) -> np.ndarray:
    """``(64, 64, 3)`` uint8: the picture of one scene in metres (``obstacles`` (n, 4) rows
    ``[x, y, yaw, side]``, ``goal`` (2,), ``agent`` (2,); as ``DualGFEnv.scene()`` gives
    it), with the goal and the agent if asked."""
    obstacles = as_float32(scene["obstacles"], "obstacles", (None, 4))
    goal_xy = as_float32(scene["goal"], "goal", (2,))
    agent_xy = as_float32(scene["agent"], "agent", (2,)) if agent else None
    return _core.navigation.render_scene(obstacles, goal_xy, agent_xy, goal)


def check_images(images: Any, batch: int | None = None) -> np.ndarray:
    """``images`` checked as pictures: a numpy array ``(B, 64, 64, 3)``, uint8 (0–255) or
    float32 (0–1, finite); returned as float32 in ``[0, 1]``. Raises a ``DTypeError``,
    ``ShapeError`` or ``NonFiniteError`` naming the problem."""
    if not isinstance(images, np.ndarray):
        raise DTypeError(f"images must be a numpy.ndarray, got {type(images).__name__}")
    expected = (IMAGE_SIZE, IMAGE_SIZE, IMAGE_CHANNELS)
    if images.ndim != 4 or images.shape[1:] != expected:
        raise ShapeError(
            f"images must have shape (B, {IMAGE_SIZE}, {IMAGE_SIZE}, {IMAGE_CHANNELS}) (RGB, "
            f"channels last), got {images.shape}"
        )
    if batch is not None and images.shape[0] != batch:
        raise ShapeError(f"{images.shape[0]} images for {batch} agent states")
    if images.dtype == np.uint8:
        return images.astype(np.float32) / 255.0
    if images.dtype != np.float32:
        raise DTypeError(f"images must be uint8 or float32, got {images.dtype}")
    if not np.isfinite(images).all():
        raise NonFiniteError("images contain a non-finite pixel (NaN or infinity)")
    if images.size and (images.min() < 0.0 or images.max() > 1.0):
        raise DTypeError("float32 images must lie in [0, 1] (uint8 images in 0–255)")
    return np.ascontiguousarray(images)
