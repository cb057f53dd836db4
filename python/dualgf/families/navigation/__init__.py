"""Navigation and Tracking (App. A.1): a disc agent, box obstacles, a goal.

The family's scene type (:class:`Box`, :class:`Scene`), its default planner settings
(``experiments/tune_dualgf.py``), its metrics (TRS, SR, TR, ACN; §5.2, App. D.10) and pictures.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from dualgf import _core
from dualgf._validation import as_float32
from dualgf.errors import DTypeError, InvalidInputError
from dualgf.families.base import ReferencePlan, TaskFamily
from dualgf.families.navigation.paper import PAPER_RESULTS
from dualgf.planners import (
    IMAGE_PLANNERS,
    LEARNED_PLANNERS,
    PLANNERS,
    PLUS_ABLATIONS,
    DualGFParams,
    DualGFPlusParams,
    LearnedParams,
    PotentialFieldParams,
    PRMParams,
    plus_ablation,
)
from dualgf.tasks import TaskInfo

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from dualgf.planning import PlanResult

#: The image networks' registry names (App. D.4; ``image_networks.py``).
IMAGE_NETWORKS: tuple[str, ...] = (
    "navigation-image",
    "navigation-image-gated",
    "navigation-image-d4",
)

__all__ = ["IMAGE_NETWORKS", "NAVIGATION", "Box", "NavigationFamily", "Scene"]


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


def _batch_mapping(scene: Mapping[str, Any], num_episodes: int) -> dict[str, np.ndarray] | None:
    """A mapping that already holds a batch (``agent`` of shape (B, 2)), checked."""
    start = scene.get("agent", scene.get("start"))
    if start is None or np.asarray(start).ndim != 2:
        return None
    b = np.asarray(start).shape[0]
    return {
        "agents": as_float32(start, "scene['agent']", (b, 2)),
        "goals": as_float32(scene.get("goal"), "scene['goal']", (b, 2)),
        "obstacles": as_float32(scene.get("obstacles"), "scene['obstacles']", (b, None, 4)),
    }


def stack_scenes(scenes: Sequence[Scene]) -> dict[str, np.ndarray]:
    """The core's scene arrays of a batch: ``agents (B, 2)``, ``goals (B, 2)``,
    ``obstacles (B, n, 4)``."""
    parts = [s.arrays() for s in scenes]
    counts = {p[2].shape[0] for p in parts}
    if len(counts) != 1:
        raise InvalidInputError(
            f"all scenes of a batch need the same number of boxes, got {sorted(counts)}"
        )
    agents, goals, obstacles = (np.ascontiguousarray(np.stack(x)) for x in zip(*parts, strict=True))
    return {"agents": agents, "goals": goals, "obstacles": obstacles}


#: DualGF settings per task (ours: chosen by ``experiments/tune_dualgf.py``, which weighs SR and
#: TRS equally, on validation episodes, seeds disjoint from evaluation: the grid on 200
#: episodes per task chose λ_0 = 16 / c′ = 2 and 16 / 0 (static / dynamic), each close to its
#: neighbours, so λ_0 ∈ {16, 32} × c′ ∈ {−8, 0, 2, 8} was then chosen over those and 500
#: further ones, seeds from 2,000,000, by the same rule on all 700; the paper gives c′ = 8,
#: λ_0 ≥ 1 only for Clustering, App. D.1). For the posterior-mean target field the same
#: procedure chose the same pairs. Tracking's pair was chosen again the same way under its
#: progress reward (grid: 16 / −2; on all 700, λ_0 ∈ {8, 16, 32} × c′ ∈ {−8, −2, 0, 2, 8}:
#: 16 / 0; under the target-density reward it was 32 / −8). μ_λ = 0.01 is the paper's (§4.1).
_DUALGF: dict[str, DualGFParams] = {
    "navigation-static": DualGFParams(lambda0=16.0, c_prime=0.0),
    "navigation-dynamic": DualGFParams(lambda0=16.0, c_prime=0.0),
    "tracking": DualGFParams(lambda0=16.0, c_prime=0.0),
}


#: DualGF with the image fields (App. D.4), per task (ours): chosen on 200 validation episodes
#: (seeds from 1,000,000) by the rule of ``experiments/tune_dualgf.py`` (the highest SR / max SR
#: + TRS / max TRS) over λ_0 ∈ {1, 2, 4, 8, 16, 32} × c′ ∈ {−8, −2, 0, 2, 8}, with the sweep
#: specs ``tune-image-<task>`` (``dualgf sweep tune-image-navigation-static``, ...). The rule
#: trades SR for TRS more here than with the state fields: at the state fields' 16 / 0 the
#: image fields' validation SR / TRS were 0.96 / 12.7, 0.92 / 7.3, 0.98 / 2.0; at the chosen
#: pairs 0.65 / 32.4, 0.42 / 21.7, 0.81 / 3.6 (docs/concepts/image-fields.md).
_DUALGF_IMAGE_BASE: dict[str, DualGFParams] = {
    "navigation-static": DualGFParams(lambda0=8.0, c_prime=-8.0),
    "navigation-dynamic": DualGFParams(lambda0=8.0, c_prime=-8.0),
    "tracking": DualGFParams(lambda0=8.0, c_prime=2.0),
}
_DUALGF_IMAGE: dict[str, dict[str, DualGFParams]] = {
    task: {
        "dualgf-image": params,
        "dualgf-image-fixed": replace(params, rule="fixed"),
        "dualgf-image-wo-sup": replace(params, rule="zero"),
    }
    for task, params in _DUALGF_IMAGE_BASE.items()
}


#: DualGF+ settings per task (ours: chosen on validation episodes by
#: ``experiments/tune_dualgf_plus.py``; the ablations switch one part off). The circling escape
#: (``circling_window``) was chosen last, at the other settings: on 200 validation episodes
#: it raised Navigation (dynamic)'s SR ∧ reached from 0.690 to 0.720 (SR 0.925 → 0.920),
#: changed nothing in the static layout, and in Tracking cost 0.010 SR for 0.005 SR ∧
#: reached, so it is off there. The clearances were chosen again for the box-offset support
#: field (the lookahead and the circling window kept): Tracking's went 1.0 / 1.6 → 1.2 / 1.3.
#: The follower's gain ``k`` and the barrier rate ``α`` were chosen last, from k ∈ {0.5, 0.8,
#: 1.0, 1.2} × α ∈ {0.5, 0.7, 1.0} at the other settings (``--follow-gain``,
#: ``--barrier-rate``): the static layout keeps the defaults (0.5 / 0.5). In the dynamic task
#: the clearances were then chosen again with them (d_safe ∈ {1.0, 1.1, 1.2, 1.3} × d_f ∈
#: {1.2, 1.3, 1.5} × k ∈ {0.8, 1.0} × α ∈ {0.7, 1.0}): 1.2 / 1.3 / 0.8 / 1.0 → 1.0 / 1.2 /
#: 1.0 / 1.0. For the gated support field all four were chosen again together (d_safe ∈
#: {0.8, 1.0, 1.2, 1.4} × d_f ∈ {1.1, 1.2, 1.3, 1.5, 1.7} × k ∈ {0.5, 1.0, 1.2} × α ∈ {0.5,
#: 1.0}, 200 episodes; the two best per task then on 500 further ones, seeds from
#: 2,000,000, the better over all 700 taken): static 1.0 / 1.1 / 0.5 / 0.5 → 1.0 / 1.2 / 1.0
#: / 0.5, dynamic 1.0 / 1.2 → 1.0 / 1.1, Tracking's k 1.2 kept. For the goal-skip target
#: field the same grid and procedure: static d_f 1.2 → 1.1, dynamic k 1.0 → 1.2, Tracking
#: unchanged but for its lookahead: with this target field K = 50 cost 5.9 field rows per
#: step in Tracking (5.6× DualGF's step, above issue "DualGF+"'s 5× bound), and of K ∈ {20,
#: 30, 40, 50} on the 700 validation episodes the best within the bound is K = 30 (3.9–4.1
#: rows; K = 40, the best overall by 0.012, costs 4.9–5.2). For the posterior-mean target
#: field the clearances were chosen again around these (static d_safe ∈ {0.9, 1.0, 1.1} ×
#: d_f ∈ {1.1, 1.2, 1.3}, dynamic {0.8, 0.9, 1.0, 1.1} × {1.0, 1.1, 1.2, 1.3}, Tracking
#: {0.9, 1.0, 1.1, 1.2} × {1.1, 1.2, 1.3, 1.5}; 200 episodes, the two best per task then on
#: 500 further ones): static kept, dynamic 1.0 / 1.1 → 1.0 / 1.2 (SR / SR ∧ reached over
#: the 700: 0.971 / 0.837 against 0.951 / 0.839 for 0.9 / 1.2), Tracking 1.2 / 1.3 → 1.0 /
#: 1.3 (0.981 / 0.880 against 0.979 / 0.881 for 1.0 / 1.2).
_DUALGF_PLUS: dict[str, DualGFPlusParams] = {
    "navigation-static": DualGFPlusParams(
        safe_clearance=1.0,
        follow_clearance=1.1,
        lookahead=30,
        circling_window=12,
        follow_gain=1.0,
    ),
    "navigation-dynamic": DualGFPlusParams(
        safe_clearance=1.0,
        follow_clearance=1.2,
        lookahead=50,
        circling_window=12,
        follow_gain=1.2,
        barrier_rate=1.0,
    ),
    "tracking": DualGFPlusParams(
        safe_clearance=1.0,
        follow_clearance=1.3,
        lookahead=30,
        follow_gain=1.2,
        barrier_rate=1.0,
    ),
}

#: DualGF+ settings for the exact fields (the ``dualgf-plus-exact-tuned`` reference row;
#: ours): the same planner with the support read at a lower noise level ``support_t``, its
#: clearances, the follower's gain ``k`` and the barrier rate ``α``, chosen on 200
#: validation episodes with exact fields by ``experiments/tune_dualgf_plus.py --exact``, the
#: two best then on 500 further ones (seeds from 2,000,000) and the better over all 700
#: taken (docs/concepts/dualgf-plus.md; the grids are in the tuner's docstring). The static
#: layout solved every episode at every level up to 0.004 at k = α = 0.5, so its tie went to
#: the highest TRS and it was not searched again. Lookahead and circling window are the
#: shipped rows'.
#: Per task: ``(support_t, d_safe, d_f, k, α)``.
_EXACT_TUNED: dict[str, tuple[float, float, float, float, float]] = {
    "navigation-static": (0.002, 1.2, 1.4, 0.5, 0.5),
    "navigation-dynamic": (0.003, 1.4, 1.6, 1.0, 1.0),
    "tracking": (0.003, 1.4, 1.8, 1.0, 1.0),
}
#: The ``dualgf-plus-exact-tuned`` row's settings: the shipped row's with those above.
_DUALGF_PLUS_EXACT: dict[str, DualGFPlusParams] = {
    task: replace(
        _DUALGF_PLUS[task],
        support_t=support_t,
        safe_clearance=safe,
        follow_clearance=follow,
        follow_gain=gain,
        barrier_rate=rate,
    )
    for task, (support_t, safe, follow, gain, rate) in _EXACT_TUNED.items()
}


#: An episode *reaches* its goal when the agent centre ends this close to it, in metres
#: (ours: a little under the agent's radius of 0.015 m, so the disc covers the goal).
REACH_RADIUS_M = 0.0125


def goal_redraws(goals: np.ndarray) -> np.ndarray:
    """``(T, B)``: whether step ``t`` re-drew the goal (Tracking's reached goals), from the
    ``(T + 1, B, 2)`` goals of the states."""
    return np.any(goals[1:] != goals[:-1], axis=-1)


def reaching_metrics(
    distances: np.ndarray, success: np.ndarray, tracking: bool, goals_reached: np.ndarray
) -> dict[str, float | None]:
    """What SR hides: whether episodes get to their goal.

    Args:
        distances: ``(T + 1, B)`` distance from the agent to its goal, metres.
        success: ``(B,)`` collision-free episodes.
        tracking: whether goals move once reached (then ``goals_reached`` counts them).
        goals_reached: ``(B,)`` goals reached per episode (Tracking).

    Returns:
        ``reached``: the fraction of episodes that end within :data:`REACH_RADIUS_M` of the
        goal (Tracking: goals reached per episode); ``sr_reached``: the fraction that are
        collision-free and reach it (Tracking: collision-free with at least one goal);
        ``settled``: of the collision-free episodes that came within the radius at some
        step, the fraction that end within it (``None`` in Tracking, or if none came).
    """
    near = distances <= REACH_RADIUS_M
    if tracking:
        return {
            "reached": float(goals_reached.mean()),
            "sr_reached": float((success & (goals_reached >= 1)).mean()),
            "settled": None,
        }
    ends = near[-1]
    came = success & near.any(axis=0)
    return {
        "reached": float(ends.mean()),
        "sr_reached": float((success & ends).mean()),
        "settled": float(ends[came].mean()) if came.any() else None,
    }


#: The learned baselines' penalty per body touched and step (:meth:`collision_penalty`).
COLLISION_PENALTY: float = 1.0


class NavigationFamily(TaskFamily):
    """Navigation (static / dynamic) and Tracking."""

    name = "navigation"
    #: The shipped target field's network: a skip linear in ``g − s_a`` carries the Gaussian
    #: pull of App. D.8's target score, and the MLP only its truncation term, which is a
    #: function of the posterior mean ``m`` of the target given the noisy state (the MLP's
    #: only input besides t and the boxes) and vanishes where ``m`` is far from every box and
    #: wall (the gate; docs/concepts/fields.md).
    network = "navigation-posterior-mlp"
    #: The shipped support field's network: the same with each box's nearest-point offset
    #: (it reads the free space's boundary off box corners as the exact field does, where the
    #: plain network read it too far) and its output gated by the clearance (it falls off in
    #: the open as the exact score does; docs/concepts/fields.md).
    support_network = "navigation-gated-mlp"
    #: Every planner but Ball Rearrangement's TarGF(ORCA) and Heuristic(SAC).
    planners = tuple(p for p in PLANNERS if p not in ("targf-orca", "heuristic-sac"))
    field_sets = ("state", "image")
    field_set_networks = MappingProxyType({"image": IMAGE_NETWORKS})
    gym_ids: ClassVar[Mapping[str, str]] = {
        "navigation-static": "dualgf/NavigationStatic-v0",
        "navigation-dynamic": "dualgf/NavigationDynamic-v0",
        "tracking": "dualgf/Tracking-v0",
    }
    #: App. A.1: 1000 agents per layout (200 layouts).
    policy_features = "dualgf.families.navigation.features:NavigationFeatures"
    curve_metrics = (("trs", "TRS"), ("sr", "SR"), ("sr_reached", "SR ∧ reached"))
    figures = "dualgf.families.navigation.figures"
    network_modules = (
        "dualgf.families.navigation.networks",
        "dualgf.families.navigation.image_networks",
    )
    #: DualGF, DualGF-settle and DualGF+ with the exact fields of App. D.8
    #: (:mod:`dualgf.families.navigation.exact`), same settings and episodes: what each
    #: planner achieves when the fields are perfect; and DualGF+ with the exact fields at
    #: the settings chosen for them (``_DUALGF_PLUS_EXACT``: the support read at a lower
    #: noise level).
    references = (
        "dualgf-exact",
        "dualgf-settle-exact",
        "dualgf-plus-exact",
        "dualgf-plus-exact-tuned",
    )
    paper_results = PAPER_RESULTS
    tables = (
        ("Table 1", ("trs", "sr")),
        ("Table 4", ("tr", "sr")),
        ("ACN and time", ("acn", "ms_per_step")),
        ("Reaching the goal", ("reached", "sr_reached", "settled")),
    )
    metric_titles: ClassVar[Mapping[str, str]] = {
        "trs": "TRS",
        "sr": "SR",
        "tr": "TR (successful episodes)",
        "acn": "ACN",
        "ms_per_step": "ms per step",
        "reached": "reached (Tracking: goals per episode)",
        "sr_reached": "SR ∧ reached",
        "settled": "settled",
    }
    metric_digits: ClassVar[Mapping[str, int]] = {
        "trs": 1,
        "sr": 2,
        "tr": 1,
        "acn": 3,
        "ms_per_step": 3,
        "reached": 2,
        "sr_reached": 2,
        "settled": 2,
    }

    def scene_arrays(self, scenes: Any, num_episodes: int, info: TaskInfo) -> dict[str, np.ndarray]:
        if isinstance(scenes, Mapping):
            batch = _batch_mapping(scenes, num_episodes)
            if batch is not None:
                if len(batch["agents"]) == 1 and num_episodes > 1:
                    batch = {k: np.repeat(v, num_episodes, axis=0) for k, v in batch.items()}
                return batch
        if isinstance(scenes, Scene | Mapping):
            scenes = [scenes] * num_episodes
        elif isinstance(scenes, Sequence) and not isinstance(scenes, str) and scenes:
            if num_episodes not in (1, len(scenes)):
                raise InvalidInputError(
                    "num_episodes must be 1 or len(scenes) when scenes are given"
                )
        else:
            raise DTypeError(
                f"a navigation scene is a dualgf.scenes.Scene, a mapping with 'start', 'goal' "
                f"and 'obstacles', or a non-empty list of them, got {scenes!r}"
            )
        return stack_scenes([s if isinstance(s, Scene) else Scene.from_mapping(s) for s in scenes])

    def reference_plan(self, name: str, task: str) -> ReferencePlan | None:
        """The exact-field rows: their planner with the exact fields."""
        if name not in self.references:
            return None
        planner, params = self._reference_planner(name, task)
        return ReferencePlan(planner, "exact", params)

    def reference_settings(self, name: str, task: str) -> dict[str, Any]:
        from dualgf.families.navigation.exact import DEFAULT_CELL_M

        _, params = self._reference_planner(name, task)
        return {"params": repr(params), "cell_m": DEFAULT_CELL_M}

    def _reference_planner(self, name: str, task: str) -> tuple[str, Any]:
        """The planner and settings of reference row ``name``."""
        if name == "dualgf-plus-exact-tuned":
            if task not in _DUALGF_PLUS_EXACT:
                raise InvalidInputError(f"no planner settings for task {task!r}")
            return "dualgf-plus", _DUALGF_PLUS_EXACT[task]
        planner = name.removesuffix("-exact")
        return planner, self.default_params(planner, task)

    def exact_fields(self, task: str) -> tuple[Any, Any]:
        from dualgf.families.navigation.exact import exact_fields

        return exact_fields()

    def default_params(self, planner: str, task: str) -> Any:
        self.check_planner(planner)
        if task not in _DUALGF:
            raise InvalidInputError(f"no planner settings for task {task!r}")
        if planner == "dualgf":
            return _DUALGF[task]
        if planner == "dualgf-settle":
            return replace(_DUALGF[task], settle=True)
        if planner == "dualgf-fixed":
            return replace(_DUALGF[task], rule="fixed")
        if planner == "dualgf-wo-sup":
            return replace(_DUALGF[task], rule="zero")
        if planner in IMAGE_PLANNERS:
            return _DUALGF_IMAGE[task][planner]
        if planner in PLUS_ABLATIONS:
            return plus_ablation(_DUALGF_PLUS[task], planner)
        if planner == "prm":
            return PRMParams()
        if planner in LEARNED_PLANNERS:
            return LearnedParams()
        return PotentialFieldParams()

    def picture(self, scene: Mapping[str, np.ndarray], info: TaskInfo) -> np.ndarray:
        """App. D.4's ``64 × 64 × 3`` picture of the scene with the goal and the agent (the
        image fields read it without the agent; :mod:`dualgf.families.navigation.images`)."""
        from .images import scene_image

        return scene_image(scene, goal=True, agent=True)

    def collision_penalty(self, task: str) -> float:
        """Ours: 1 per body touched. Navigation's reward is at most 1 per step (a Gaussian of
        the distance to the goal), so a collision costs a step at the goal; in Tracking, one
        goal reached."""
        return COLLISION_PENALTY

    def summarize(self, result: PlanResult) -> dict[str, float | None]:
        """TRS, SR, TR (over successful episodes; ``None`` if none), ACN, ms per step, and
        the :func:`reaching_metrics`."""
        summary = _core.summarize_episodes(
            np.ascontiguousarray(result.rewards, dtype=np.float32),
            np.ascontiguousarray(result.collisions, dtype=np.uint32),
        )
        summary["ms_per_step"] = result.ms_per_step()
        goals = self.goals(result)
        distances = np.linalg.norm(self.positions(result) - goals, axis=-1)
        goals_reached = goal_redraws(goals).sum(axis=0)
        summary.update(
            reaching_metrics(distances, result.success, result.task == "tracking", goals_reached)
        )
        return summary

    def positions(self, result: PlanResult) -> np.ndarray:
        """``(T + 1, B, 2)`` agent positions in metres."""
        info = result.task_info
        return info.layout.agent_part(result.states).astype(np.float64) * info.position_scale

    def goals(self, result: PlanResult) -> np.ndarray:
        """``(T + 1, B, 2)`` goal positions in metres (they move in Tracking)."""
        info = result.task_info
        start = info.layout.offset("goal")
        return result.states[..., start : start + 2].astype(np.float64) * info.position_scale

    def one_scene(self, batch: Mapping[str, np.ndarray], index: int) -> dict[str, np.ndarray]:
        """Episode ``index``'s scene: ``agent (2,)``, ``goal (2,)``, ``obstacles (n, 4)``."""
        one = super().one_scene(batch, index)
        return {"agent": one["agents"], "goal": one["goals"], "obstacles": one["obstacles"]}

    def draw_scene(self, ax: Axes, scene: Mapping[str, np.ndarray], info: TaskInfo) -> None:
        from dualgf.plotting import draw_scene

        draw_scene(ax, scene, info)


#: The Navigation family.
NAVIGATION = NavigationFamily()
