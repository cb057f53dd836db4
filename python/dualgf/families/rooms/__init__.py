"""Room Rearrangement (App. A.3): a bedroom's furniture moved as boxes that translate and
rotate, towards the layouts of real bedrooms.

The paper's rooms are 3D-FRONT's, which may not be redistributed; the core generates a fixed,
seeded set of bedrooms instead (:mod:`dualgf.families.rooms.dataset`). Numbers on this set are
not comparable with the paper's. The state is padded to 8 object slots with a presence entry
each (``dualgf_sim::rooms::encoding``), so rooms of 3–8 objects plan in one batch. The
family's scenes (the core's named arrays, :data:`SCENE_ARRAYS`), default settings and metrics
(the coverage score in both readings, :func:`coverage_scores`; ACN over object pairs; SR
of App. D.5: fewer collisions in an episode than objects).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from functools import cache
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from dualgf import _core
from dualgf.errors import DTypeError, InvalidInputError
from dualgf.families.base import TaskFamily
from dualgf.planners import LEARNED_PLANNERS, DualGFParams, LearnedParams
from dualgf.tasks import TaskInfo

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from dualgf.planning import PlanResult

__all__ = [
    "ROOMS",
    "ROOM_DUALGF",
    "ROOM_DUALGF_FIXED",
    "SCENE_ARRAYS",
    "RoomFamily",
    "coverage_scores",
]

#: The arrays of a batch of room scenes (metres, radians), room first, 8 object slots:
#: ``half_extents (B, 2)``, ``counts (B,)``, ``labels (B, 8)`` (−1 past the count),
#: ``poses (B, 8, 3)`` (``x, y, yaw``), ``sizes (B, 8, 2)`` (width, depth).
SCENE_ARRAYS = ("half_extents", "counts", "labels", "poses", "sizes")
#: The Oracle's noise on positions, normalised units (ours, as the balls': 0.01, about
#: 2.5 cm in a room of 5 m; the paper's "small Gaussian noise" has no size).
ORACLE_NOISE = 0.01
#: DualGF's settings for rooms, chosen on 664 validation episodes (83 rooms generated from
#: seed 1, each in its 8 views, shuffled from seed 1 000 000; ``experiments/tune_rooms.py``,
#: docs/families/rooms.md): the lowest CS (B.2) among the adaptive settings λ_0 ∈ {0.1, 0.3, 1}
#: × c′ ∈ {0, 1, 2, 4, 8} whose ACN is at most a third of wo Sup's (0.701): λ_0 = 0.3, c′ = 4
#: (CS 0.120 / 0.580, ACN 0.230). The ball tasks' λ_0 = 1, c′ = 8 barely moves the objects
#: (CS 0.205 / 0.643; the starts' reference-code CS is 0.227).
ROOM_DUALGF = DualGFParams(lambda0=0.3, c_prime=4.0)
#: DualGF (Fixed)'s λ by the same rule from λ ∈ {0.3, 1, 3}: λ = 1 (CS 0.115 / 0.543, ACN
#: 0.191), better than the adaptive rule's choice in both.
ROOM_DUALGF_FIXED = DualGFParams(lambda0=1.0, c_prime=0.0, rule="fixed")
#: TarGF's room SAC reward weights (learning-baselines notes §4): r = 5 r_sim + 1 r_col.
ROOM_LIKELIHOOD_WEIGHT, ROOM_COLLISION_WEIGHT = 5.0, 1.0


class RoomFamily(TaskFamily):
    """Room Rearrangement: one task, ``room``."""

    name = "rooms"
    network = "room-gnn"
    planners = ("dualgf", "dualgf-wo-sup", "dualgf-fixed", "targf-sac", "gail", "rce")
    gym_ids: ClassVar[Mapping[str, str]] = {"room": "dualgf/Room-v0"}
    network_modules = ("dualgf.families.rooms.networks",)
    figures = "dualgf.families.rooms.figures"
    policy_features = "dualgf.families.rooms.features:RoomFeatures"
    curve_metrics = (("cs", "CS (reference code)"), ("acn", "ACN"), ("sr", "SR"))
    #: GAIL's and RCE's examples: every training view once (6 048), and 20 000 support
    #: examples (ours: 70 s to draw; the field's 100 000 take 348 s).
    learned_example_counts: ClassVar[Mapping[str, int]] = MappingProxyType(
        {"target": 6048, "support": 20_000}
    )
    #: The Oracle (§5.3): the test rooms' unshuffled views with small noise on every pose.
    references = ("oracle",)
    tables = (
        (
            "Room Rearrangement: coverage and collisions",
            ("cs", "cs_average", "acn", "sr", "sr_events"),
        ),
        ("Room Rearrangement: the shuffled starts", ("cs_start", "cs_average_start")),
        ("Room Rearrangement: time", ("ms_per_step",)),
    )
    metric_titles: ClassVar[Mapping[str, str]] = {
        "cs": "CS (reference code: min of mins, squared L2)",
        "cs_average": "CS (B.2: average L2)",
        "cs_start": "CS of the starts (reference code)",
        "cs_average_start": "CS of the starts (B.2)",
        "acn": "ACN (object pairs)",
        "sr": "SR (< objects collisions: touching pairs per step)",
        "sr_events": "SR (< objects collisions: contact events)",
        "ms_per_step": "ms per step",
    }
    metric_digits: ClassVar[Mapping[str, int]] = {
        "cs": 3,
        "cs_average": 3,
        "cs_start": 3,
        "cs_average_start": 3,
        "acn": 3,
        "sr": 2,
        "sr_events": 2,
        "ms_per_step": 3,
    }

    def shipped_field(self, task: str, kind: str, field_set: str = "state") -> str:
        self.check_field_set(field_set)
        return f"room-{kind}.safetensors"

    def observation_bounds(self, info: TaskInfo) -> tuple[np.ndarray, np.ndarray]:
        """Poses and sizes in ``[-1, 1]``; labels in ``[0, 9]``; the room's entries and the
        presence flags in ``[0, 1]``."""
        layout = info.layout
        low = np.full(layout.dim, -1.0, dtype=np.float32)
        high = np.full(layout.dim, 1.0, dtype=np.float32)
        low[:3], high[:3] = 0.0, 1.0
        for i in range(layout.objects):
            shape = layout.offset(f"shape{i}")
            low[shape + 2], high[shape + 2] = 0.0, 9.0
            present = layout.offset(f"present{i}")
            low[present], high[present] = 0.0, 1.0
        return low, high

    def scene_arrays(self, scenes: Any, num_episodes: int, info: TaskInfo) -> dict[str, np.ndarray]:
        """A mapping of :data:`SCENE_ARRAYS` with the batch first (one room is repeated
        ``num_episodes`` times); the core checks every room."""
        if not isinstance(scenes, Mapping):
            raise DTypeError(f"room scenes are a mapping of {SCENE_ARRAYS}, got {scenes!r}")
        missing = [k for k in SCENE_ARRAYS if k not in scenes]
        if missing:
            raise InvalidInputError(f"room scenes lack {missing} (a room has {SCENE_ARRAYS})")
        dtypes = {"counts": np.int64, "labels": np.int64}
        arrays = {
            k: np.ascontiguousarray(np.asarray(scenes[k]), dtype=dtypes.get(k, np.float32))
            for k in SCENE_ARRAYS
        }
        batch = arrays["counts"].reshape(-1).shape[0]
        if batch == 1 and num_episodes > 1:
            arrays = {
                k: np.repeat(
                    v.reshape(1, *v.shape[-(v.ndim - 1) :]) if v.ndim > 1 else v.reshape(1),
                    num_episodes,
                    axis=0,
                )
                for k, v in arrays.items()
            }
        elif batch != num_episodes:
            raise InvalidInputError(
                f"num_episodes must be 1 or the number of rooms ({batch}) when rooms are given"
            )
        return arrays

    def collision_penalty(self, task: str) -> float:
        """TarGF's room SAC weighs its terms λ_sim = 5, λ_col = 1 (learning-baselines notes
        §4), with ``r_col`` the collisions per object: a colliding pair gives each of its
        two objects one, so ``2 λ_col / (λ_sim N)`` per pair on our normalised increment,
        with ``N`` = 8 slots (one number for every room)."""
        return 2.0 * ROOM_COLLISION_WEIGHT / (ROOM_LIKELIHOOD_WEIGHT * 8)

    def default_params(self, planner: str, task: str) -> Any:
        """Chosen on validation rooms (:data:`ROOM_DUALGF`, :data:`ROOM_DUALGF_FIXED`)."""
        self.check_planner(planner)
        if planner in LEARNED_PLANNERS:
            return LearnedParams()
        if planner == "dualgf-fixed":
            return ROOM_DUALGF_FIXED
        return replace(ROOM_DUALGF, rule="zero") if planner == "dualgf-wo-sup" else ROOM_DUALGF

    def summarize(self, result: PlanResult) -> dict[str, float | None]:
        """The coverage score in both readings of the final states and of the starts
        (:func:`coverage_scores`; ``None`` when no episode started from a test room), ACN
        (colliding object pairs per step), SR (App. D.5: fewer collisions in an episode than
        the room has objects) in two readings of a collision (``sr``: a touching pair at a
        step; ``sr_events``: a contact event, a pair that touches and did not the step
        before), and ms per step."""
        info = result.task_info
        counts = result.states[0][:, _presence_columns(info)].sum(axis=1)
        per_episode = result.collisions.sum(axis=0)
        cs, cs_average = coverage_scores(info, result.states[0], result.states[-1])
        cs_start, cs_average_start = coverage_scores(info, result.states[0], result.states[0])
        return {
            "cs": cs,
            "cs_average": cs_average,
            "cs_start": cs_start,
            "cs_average_start": cs_average_start,
            "acn": float(result.collisions.mean()),
            "sr": float((per_episode < counts).mean()),
            "sr_events": float((result.contact_events.sum(axis=0) < counts).mean()),
            "episodes": float(result.num_episodes),
            "ms_per_step": result.ms_per_step(),
        }

    def reference_metrics(
        self, name: str, task: str, episodes: int, seed: int, horizon: int | None = None
    ) -> dict[str, float | None]:
        """The Oracle: every test view (664, whatever ``episodes``) with Gaussian noise of
        :data:`ORACLE_NOISE` on each object's position, scored as final states."""
        if name != "oracle":
            return super().reference_metrics(name, task, episodes, seed, horizon)
        from dualgf.tasks import get_task

        info = get_task(task)
        views = _test_views()
        finals = views.copy()
        columns = _position_columns(info)
        present = np.repeat(views[:, _presence_columns(info)], 2, axis=1)
        noise = np.random.default_rng(seed).normal(0.0, ORACLE_NOISE, (len(views), len(columns)))
        finals[:, columns] += (noise * present).astype(np.float32)
        cs, cs_average = coverage_scores(info, views, finals)
        return {"cs": cs, "cs_average": cs_average}

    def positions(self, result: PlanResult) -> np.ndarray:
        """``(T + 1, B, 8, 2)`` object centres in normalised units (0 on padding)."""
        layout = result.task_info.layout
        columns = [layout.offset(f"object{i}") for i in range(layout.objects)]
        xy = np.stack([result.states[..., [c, c + 1]] for c in columns], axis=-2)
        return xy

    def draw_scene(self, ax: Axes, scene: Mapping[str, np.ndarray], info: TaskInfo) -> None:
        """One room from above (``scene``: one room's arrays of :data:`SCENE_ARRAYS`): its
        walls, each object as its box coloured by class (tab10, in
        :data:`dataset.LABELS` order) with a tick on its front edge."""
        import matplotlib.pyplot as plt
        from matplotlib.patches import Polygon, Rectangle

        colours = plt.get_cmap("tab10").colors
        hw, hd = np.asarray(scene["half_extents"], dtype=np.float64).reshape(2)
        ax.add_patch(Rectangle((-hw, -hd), 2 * hw, 2 * hd, fill=False, lw=1.5, color="k"))
        labels = np.asarray(scene["labels"]).reshape(-1)
        poses = np.asarray(scene["poses"], dtype=np.float64).reshape(-1, 3)
        sizes = np.asarray(scene["sizes"], dtype=np.float64).reshape(-1, 2)
        for j in range(int(np.asarray(scene["counts"]).reshape(()))):
            (x, y, yaw), (w, d) = poses[j], sizes[j]
            c, s = np.cos(yaw), np.sin(yaw)
            local = np.array([[-w, -d], [w, -d], [w, d], [-w, d]]) / 2
            corners = local @ np.array([[c, s], [-s, c]]) + (x, y)
            colour = colours[labels[j]]
            ax.add_patch(Polygon(corners, closed=True, fc=colour, ec="k", lw=0.5, alpha=0.8))
            front = corners[2:] * 0.8 + np.array([x, y]) * 0.2
            ax.plot(front[:, 0], front[:, 1], color="k", lw=1)
        ax.set_xlim(-2.9, 2.9)
        ax.set_ylim(-2.9, 2.9)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])


def _presence_columns(info: TaskInfo) -> list[int]:
    return [info.layout.offset(f"present{i}") for i in range(info.layout.objects)]


def _position_columns(info: TaskInfo) -> list[int]:
    offsets = [info.layout.offset(f"object{i}") for i in range(info.layout.objects)]
    return [c for o in offsets for c in (o, o + 1)]


def _shape_columns(info: TaskInfo) -> list[int]:
    offsets = [info.layout.offset(f"shape{i}") for i in range(info.layout.objects)]
    return [c for o in offsets for c in (o, o + 1, o + 2)]


@cache
def _test_views() -> np.ndarray:
    return _core.rooms.test_views()


def coverage_scores(
    info: TaskInfo,
    starts: np.ndarray,
    finals: np.ndarray,
    views: np.ndarray | None = None,
) -> tuple[float | None, float | None]:
    """The coverage score of final states ``finals`` ``(B, d)`` of episodes that began at
    ``starts`` ``(B, d)``, in two readings, on the objects' normalised positions. Each
    episode is matched to its room by the room's objects (sizes and labels, which a
    shuffle never changes); the room's references are its 8 unshuffled views: ``views``
    ``(8 R, d)``, room-major (default: the test rooms', :func:`_core.rooms.test_views`;
    :func:`dualgf.families.rooms.dataset.room_views` gives another set's).

    - ``cs``, as the reference code computes it (``coverage_score_room``): per room the
      minimum over the 8 references of the minimum over the room's end states of the
      squared L2 distance (summed over objects), then the mean over rooms.
    - ``cs_average``, as App. B.2 states it: per room the mean over the references of the
      L2 distance to the nearest end state, then the mean over rooms.

    Lower is better; ``(None, None)`` when no episode began from a test room.
    """
    views = _test_views() if views is None else np.asarray(views)
    shapes, positions = _shape_columns(info), _position_columns(info)
    room_of = {views[k, shapes].tobytes(): k // 8 for k in range(len(views))}
    episodes: dict[int, list[int]] = {}
    for b in range(starts.shape[0]):
        room = room_of.get(np.ascontiguousarray(starts[b, shapes]).tobytes())
        if room is not None:
            episodes.setdefault(room, []).append(b)
    if not episodes:
        return None, None
    mins, averages = [], []
    for room, rows in episodes.items():
        references = views[8 * room : 8 * room + 8][:, positions].astype(np.float64)
        ends = finals[rows][:, positions].astype(np.float64)
        squared = ((references[:, None, :] - ends[None, :, :]) ** 2).sum(axis=2)  # (8, E)
        mins.append(squared.min())
        averages.append(np.sqrt(squared.min(axis=1)).mean())
    return float(np.mean(mins)), float(np.mean(averages))


#: The family.
ROOMS = RoomFamily()
