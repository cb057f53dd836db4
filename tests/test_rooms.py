"""Room Rearrangement's generated bedroom set through the Python API and the CLI."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from dualgf.errors import DTypeError, InvalidInputError
from dualgf.families.rooms.dataset import LABELS, ROOMS, TEST_ROOMS, load_room_set


@pytest.fixture(scope="module")
def rooms():
    return load_room_set()


def test_the_set_has_the_reference_shape(rooms) -> None:
    assert len(rooms) == ROOMS and rooms.test.sum() == TEST_ROOMS
    assert rooms.labels.shape == (ROOMS, 8) and rooms.poses.shape == (ROOMS, 8, 3)
    assert rooms.counts.min() == 3 and rooms.counts.max() == 8
    slots = np.arange(8) < rooms.counts[:, None]
    assert ((rooms.labels >= 0) == slots).all(), "padding is exactly the slots past the count"
    assert (rooms.labels[slots] < len(LABELS)).all()
    assert ((rooms.labels == LABELS.index("bed")).sum(axis=1) == 1).all()
    assert (rooms.sizes[slots] > 0).all() and (rooms.sizes[~slots] == 0).all()
    # Every object centre lies inside its room.
    inside = np.abs(rooms.poses[..., :2]) <= rooms.half_extents[:, None, :]
    assert inside.all(axis=-1)[slots].all()


def test_the_same_seed_gives_the_same_rooms(rooms) -> None:
    again = load_room_set()
    for name in ("half_extents", "counts", "labels", "poses", "sizes", "test"):
        np.testing.assert_array_equal(getattr(rooms, name), getattr(again, name))
    other = load_room_set(seed=1, count=50, test=5)
    assert len(other) == 50 and other.test.sum() == 5
    assert not np.array_equal(other.poses, rooms.poses[:50])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"count": 0}, "count"),
        ({"count": 10, "test": 10}, "test rooms"),
        ({"count": 200_000}, "rooms"),
        ({"seed": -1}, "seed"),
        ({"test": 1.5}, "test"),
    ],
)
def test_bad_arguments_are_named(kwargs, match) -> None:
    with pytest.raises((InvalidInputError, DTypeError), match=match):
        load_room_set(**kwargs)


def test_the_command_line_writes_the_set(tmp_path, rooms) -> None:
    out = tmp_path / "rooms.npz"
    done = subprocess.run(
        [sys.executable, "-m", "dualgf", "sample", "rooms", "--out", str(out)],
        capture_output=True,
        text=True,
        check=True,
    )
    assert f"wrote {ROOMS} rooms ({TEST_ROOMS} held out)" in done.stdout
    with np.load(out, allow_pickle=False) as saved:
        np.testing.assert_array_equal(saved["poses"], rooms.poses)
        assert int(saved["seed"]) == 0
