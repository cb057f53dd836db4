"""The generated bedroom set: 839 rooms split by room into 756 for training and 83 for
testing, each a rectangle of walls and 3–8 boxes (the core's ``dualgf_sim::rooms``).

Generated from published furniture statistics, not from 3D-FRONT (``docs/families/rooms.md``)::

    from dualgf.families.rooms.dataset import load_room_set
    rooms = load_room_set()          # seed 0: the set the family uses
    rooms.counts[:5], rooms.labels[0, : rooms.counts[0]]
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dualgf import _core
from dualgf._files import atomic_output
from dualgf._validation import check_count, check_seed

__all__ = [
    "LABELS",
    "ROOMS",
    "TEST_ROOMS",
    "RoomSet",
    "load_room_set",
    "room_states",
    "room_views",
    "shuffle_rooms",
]

#: The object classes, by index (the reference code's ``bedroom_type_mapping`` order).
LABELS = (
    "bed",
    "bottom_cabinet",
    "coffee_table",
    "chair",
    "shelf",
    "table",
    "stool",
    "sofa_chair",
    "sofa",
    "top_cabinet",
)
#: Rooms in the set, and those held out for testing (the reference code's counts).
ROOMS, TEST_ROOMS = 839, 83


@dataclass(frozen=True)
class RoomSet:
    """Rooms as arrays, room first, objects padded to 8 (label −1 where there is none).

    Attributes:
        seed: the seed the set was generated from.
        half_extents: ``(N, 2)`` half the room's width and depth, metres (walls at ±).
        counts: ``(N,)`` objects per room.
        labels: ``(N, 8)`` class index (:data:`LABELS`), −1 for padding.
        poses: ``(N, 8, 3)`` centre ``x, y`` (m) and yaw (rad); an object faces its local +y.
        sizes: ``(N, 8, 2)`` width (local x) and depth (local y), metres.
        test: ``(N,)`` whether the room is held out.
    """

    seed: int
    half_extents: np.ndarray
    counts: np.ndarray
    labels: np.ndarray
    poses: np.ndarray
    sizes: np.ndarray
    test: np.ndarray

    def __len__(self) -> int:
        return len(self.counts)

    def scenes(self, rooms: np.ndarray | slice | None = None) -> dict[str, np.ndarray]:
        """The rooms (all, or those ``rooms`` indexes) as the family's scene arrays
        (``half_extents, counts, labels, poses, sizes``), what :func:`dualgf.plan` takes."""
        index = slice(None) if rooms is None else rooms
        return {
            "half_extents": self.half_extents[index],
            "counts": self.counts[index],
            "labels": self.labels[index],
            "poses": self.poses[index],
            "sizes": self.sizes[index],
        }

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Writes the set to an ``.npz`` file (plain arrays, read without pickle)."""
        path = Path(path)
        with atomic_output(path) as tmp, tmp.open("wb") as f:
            np.savez(
                f,
                seed=np.int64(self.seed),
                half_extents=self.half_extents,
                counts=self.counts,
                labels=self.labels,
                poses=self.poses,
                sizes=self.sizes,
                test=self.test,
            )
        return path


def load_room_set(seed: int = 0, count: int = ROOMS, test: int = TEST_ROOMS) -> RoomSet:
    """The generated set of ``count`` rooms from ``seed``, ``test`` of them held out; the
    defaults give the set the family uses. The same arguments give the same rooms."""
    seed = check_seed(seed)
    count = check_count(count, "count")
    test = check_count(test, "test", minimum=0)
    arrays = _core.rooms.room_set(seed, count, test)
    return RoomSet(seed=seed, test=arrays.pop("test").astype(bool), **arrays)


def shuffle_rooms(scenes: Mapping[str, np.ndarray], seed: int = 0) -> dict[str, np.ndarray]:
    """Each room of ``scenes`` (scene arrays) shuffled as the evaluation's starts are: 1000
    Brownian sub-steps, then overlaps removed by simulation; room ``i`` from its own stream
    of ``seed``. Bad rooms (overlaps, objects outside the walls, sizes ≤ 0, unknown labels,
    NaN) are refused with the room and object named."""
    return _core.rooms.shuffle(_arrays(scenes), check_seed(seed))


def room_views(scenes: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Every room of ``scenes`` in its 8 views (mirrored or not × 4 quarter turns),
    room-major: view ``k`` of room ``i`` at ``8 i + k``."""
    return _core.rooms.views(_arrays(scenes))


def room_states(scenes: Mapping[str, np.ndarray]) -> np.ndarray:
    """The family's states ``(N, 59)`` of the rooms of ``scenes`` (normalised, padded to
    8 objects)."""
    return _core.rooms.encode(_arrays(scenes))


def _arrays(scenes: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    integer = {"counts", "labels"}
    return {
        k: np.ascontiguousarray(v, dtype=np.int64 if k in integer else np.float32)
        for k, v in scenes.items()
    }
