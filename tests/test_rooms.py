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


def _user_room() -> dict[str, np.ndarray]:
    """A room of a user's own: 3 × 4 m with a bed, a nightstand and a wardrobe."""
    labels = np.full((1, 8), -1, np.int64)
    labels[0, :3] = [LABELS.index("bed"), LABELS.index("bottom_cabinet"), 1]
    poses = np.zeros((1, 8, 3), np.float32)
    sizes = np.zeros((1, 8, 2), np.float32)
    poses[0, :3] = [[0.0, -1.0, 0.0], [1.0, -1.7, 0.0], [-0.8, 1.6, np.pi]]
    sizes[0, :3] = [[1.4, 1.8], [0.5, 0.4], [1.2, 0.6]]
    return {
        "half_extents": np.array([[1.5, 2.0]], np.float32),
        "counts": np.array([3]),
        "labels": labels,
        "poses": poses,
        "sizes": sizes,
    }


def test_a_users_room_plans_with_the_shipped_fields() -> None:
    import dualgf

    result = dualgf.plan(_user_room(), task="room", num_episodes=2, seed=0, horizon=5)
    assert result.states.shape == (6, 2, 59)
    summary = result.summary()
    assert summary["cs"] is None, "a room not in the test set has no coverage reference"
    # The padding slots never move.
    assert np.all(result.states[:, :, 3 + 3 * 7 :] == 0)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda r: r["poses"].__setitem__((0, 1, 0), 0.2), "overlap"),
        (lambda r: r["poses"].__setitem__((0, 0, 0), 5.0), "past the walls"),
        (lambda r: r["sizes"].__setitem__((0, 2, 0), 0.0), "size"),
        (lambda r: r["labels"].__setitem__((0, 1), 12), "label 12"),
        (lambda r: r["counts"].__setitem__(0, 9), "1 to 8 objects"),
        (lambda r: r["poses"].__setitem__((0, 0, 2), np.nan), "finite"),
    ],
)
def test_a_bad_room_is_named(change, match) -> None:
    import dualgf
    from dualgf.errors import DualGFError

    room = _user_room()
    change(room)
    with pytest.raises(DualGFError, match=match):
        dualgf.plan(room, task="room", num_episodes=1, seed=0, horizon=2)


def test_shuffled_rooms_are_seeded_feasible_and_plan(rooms) -> None:
    import dualgf
    from dualgf.families.rooms.dataset import room_states, shuffle_rooms

    scenes = rooms.scenes(slice(0, 6))
    a, b = shuffle_rooms(scenes, seed=3), shuffle_rooms(scenes, seed=3)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
    np.testing.assert_array_equal(a["sizes"], scenes["sizes"])
    np.testing.assert_array_equal(a["labels"], scenes["labels"])
    moved = np.abs(a["poses"] - scenes["poses"]).max(axis=(1, 2))
    assert np.all(moved > 0.01), "every room is shuffled"
    c = shuffle_rooms(scenes, seed=4)
    assert not np.array_equal(a["poses"], c["poses"])
    # A room's shuffle is its own: the first three rooms alone shuffle the same.
    alone = shuffle_rooms({k: v[:3] for k, v in scenes.items()}, seed=3)
    np.testing.assert_array_equal(alone["poses"], a["poses"][:3])
    # Feasible: the environment takes them as they are (it refuses overlaps).
    result = dualgf.plan(a, task="room", num_episodes=6, seed=0, horizon=1)
    np.testing.assert_allclose(result.states[0], room_states(a), atol=1e-6)


def test_room_views_are_the_evaluations_references() -> None:
    from dualgf import _core
    from dualgf.families.rooms.dataset import room_states, room_views

    rooms = load_room_set()
    test = np.flatnonzero(rooms.test)
    views = room_views(rooms.scenes(test))
    assert len(views["counts"]) == 8 * len(test)
    np.testing.assert_array_equal(room_states(views), _core.rooms.test_views())
    np.testing.assert_array_equal(views["poses"][0], rooms.poses[test[0]])  # view 0: as is


def test_the_coverage_score_of_a_room_set_against_its_own_views() -> None:
    from dualgf.families.rooms import coverage_scores
    from dualgf.families.rooms.dataset import room_states, room_views, shuffle_rooms
    from dualgf.tasks import get_task

    info = get_task("room")
    rooms = load_room_set(seed=1, count=4, test=0)
    views = room_states(room_views(rooms.scenes()))
    starts = room_states(shuffle_rooms(room_views(rooms.scenes()), seed=0))
    assert coverage_scores(info, starts, views, views=views) == (0.0, 0.0)
    cs, cs_average = coverage_scores(info, starts, starts, views=views)
    assert cs > 0 and cs_average > 0
    assert coverage_scores(info, starts, starts) == (None, None), "not test rooms"


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda r: r["poses"].__setitem__((0, 1, 0), 0.2), "room 0: .*overlap"),
        (lambda r: r["sizes"].__setitem__((0, 2, 0), -1.0), "size"),
        (lambda r: r["poses"].__setitem__((0, 0, 2), np.inf), "finite"),
    ],
)
def test_a_bad_room_is_named_before_a_shuffle(change, match) -> None:
    from dualgf.errors import DualGFError
    from dualgf.families.rooms.dataset import shuffle_rooms

    room = _user_room()
    change(room)
    with pytest.raises(DualGFError, match=match):
        shuffle_rooms(room, seed=0)


@pytest.mark.parametrize("task", ["room", "clustering", "navigation-dynamic"])
def test_both_readings_of_a_collision(task) -> None:
    import dualgf

    result = dualgf.plan(task, planner="dualgf-wo-sup", num_episodes=16, seed=0, horizon=30)
    events, touching = result.contact_events, result.collisions
    assert events.shape == touching.shape
    assert np.all(events <= touching), "an event is a touching pair"
    assert 0 < events.sum() < touching.sum(), "contacts last more than one step"
    # Nothing touched before the first step, so its contacts are all events.
    assert np.all(events[0] == touching[0])
    summary = result.summary()
    if "sr_events" in summary:
        assert summary["sr_events"] >= summary["sr"]


def test_a_field_of_another_family_is_refused_for_rooms() -> None:
    import dualgf
    from dualgf.errors import DualGFError
    from dualgf.shipped import shipped_field_path

    navigation = shipped_field_path("navigation-static", "target")
    room_support = shipped_field_path("room", "support")
    with pytest.raises(DualGFError, match="made for layout"):
        dualgf.plan("room", fields=(navigation, room_support), num_episodes=1, horizon=2)
    # The support field in the target's place is refused too (its kind is named).
    with pytest.raises(DualGFError, match="made for kind 'support'"):
        dualgf.plan("room", fields=(room_support, room_support), num_episodes=1, horizon=2)
