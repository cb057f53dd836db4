"""Ball Rearrangement (App. A.2): Circling, Clustering, Circling+Clustering.

21 balls (3 classes × 7) in a walled 0.6 m × 0.6 m table; the planner moves all of them
(the agent part is every ball's position, interleaved with its class label). The goal is
a distribution, not a state: a circle anywhere, clusters by colour. The family's scene
type (:class:`BallScene`), default planner settings, metrics (pseudo-likelihood, App. B.1;
ACN over ball pairs; the relaxed SR of App. D.5) and pictures.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from functools import cache
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from dualgf import _core
from dualgf._validation import as_float32
from dualgf.errors import DTypeError, InvalidInputError
from dualgf.families.base import ReferencePlan, TaskFamily
from dualgf.layout import StateLayout
from dualgf.planners import (
    LEARNED_PLANNERS,
    PLUS_ABLATIONS,
    DualGFParams,
    DualGFPlusParams,
    LearnedParams,
    TarGFORCAParams,
    plus_ablation,
)
from dualgf.tasks import TaskInfo, get_task

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from dualgf.planning import PlanResult

__all__ = ["BALLS", "BallFamily", "BallScene"]

#: Colours of the three classes (red, green, blue as in EbOR).
CLASS_COLORS: tuple[str, str, str] = ("#d62728", "#2ca02c", "#1f77b4")

#: App. B.2: the coverage score's fixed target examples, 50 for Clustering and 20 for the
#: other tasks (reference code: ``len(trajs) // 2`` or ``// 5`` of 100), drawn with this
#: seed (ours; the reference code seeds them with ``seed + 10``).
COVERAGE_EXAMPLES: Mapping[str, int] = MappingProxyType(
    {"circling": 20, "clustering": 50, "circling-clustering": 20}
)
COVERAGE_SEED = 10

#: The reference SAC's collision weight λ_col per task (reference-environments §3).
BALL_COLLISION_WEIGHT: Mapping[str, float] = MappingProxyType(
    {"circling": 3.0, "clustering": 5.0, "circling-clustering": 5.0}
)

#: The Oracle's perturbation of target examples, normalised units (ours: 0.01, i.e.
#: 2.75 mm, a tenth of a ball radius; the paper's "small Gaussian noise" has no size).
ORACLE_NOISE = 0.01


@cache
def coverage_reference(task: str) -> np.ndarray:
    """The fixed target examples of ``task``'s coverage score (App. B.2)."""
    from dualgf.examples import sample_target_examples

    return sample_target_examples(task, COVERAGE_EXAMPLES[task], seed=COVERAGE_SEED).states


@dataclass(frozen=True)
class BallScene:
    """A ball scene: ``positions (n, 2)`` in metres and integer ``classes (n,)`` in 0..2.

    Overlapping balls are refused (the overlap removal of App. A.2 applies to sampled
    states only), as are balls outside the walls.
    """

    positions: np.ndarray
    classes: np.ndarray

    @classmethod
    def from_mapping(cls, scene: Mapping[str, object]) -> BallScene:
        """From ``{"positions": (n, 2), "classes": (n,)}``."""
        if "positions" not in scene or "classes" not in scene:
            raise InvalidInputError("a ball scene needs 'positions' (n, 2) and 'classes' (n,)")
        return cls.of(scene["positions"], scene["classes"])

    @classmethod
    def of(cls, positions: object, classes: object) -> BallScene:
        """A checked scene from arrays."""
        pos = as_float32(positions, "positions", (None, 2))
        labels = np.asarray(classes)
        if not np.issubdtype(labels.dtype, np.integer):
            raise DTypeError(f"classes must be integers, got dtype {labels.dtype}")
        if labels.shape != (pos.shape[0],):
            raise InvalidInputError(
                f"classes must have shape ({pos.shape[0]},) to match positions, got {labels.shape}"
            )
        return cls(pos, labels.astype(np.int64))


#: DualGF+ on the balls (ours): DualGF's nominal step (adaptive λ, App. D.1's λ_0 = 1,
#: c′ = 8) made safe by the barrier read per ball from the support field; no escape (there
#: are no obstacles to go round: the balls are each other's obstacles). Without the barrier
#: it is DualGF (its summary on 50 validation episodes of Clustering is DualGF's to the
#: digit; the states differ in the last bits). On those episodes
#: (``experiments/sweep_balls.py --plus``) the whole-state barrier costs far more log PL than it
#: saves ACN (d_safe = 0: −185 against DualGF's −170), the per-ball one trades them along
#: DualGF's own λ_0 frontier; ``d_safe = 0.5`` is the largest clearance whose log PL stays
#: within 1.5 of DualGF's (docs/reproduction/balls.md).
BALL_DUALGF_PLUS = DualGFPlusParams(
    lambda0=1.0,
    c_prime=8.0,
    rule="adaptive",
    safe_clearance=0.5,
    object_barrier=True,
    escape=False,
)

#: The same with the reference code's per-component controller (``step_norm="inf"``: the
#: fastest ball at v_max), whose clearance was chosen for it: on 200 validation episodes of
#: Clustering (``experiments/sweep_balls.py --episodes 200 --step-norm inf --plus ...``) the
#: largest ``d_safe`` whose log PL is at least DualGF's with that controller (−79.9, ACN
#: 2.41): 0.25 / 0.3 / 0.35 / 0.4 / 0.5 gave −79.7 / −79.4 / −79.6 / −80.5 / −81.0 at ACN
#: 2.32 / 2.26 / 2.22 / 2.18 / 2.04. With Eq. 11 every clearance costs log PL (0.2: −178.1
#: against −177.4), so that one keeps the rule above.
BALL_DUALGF_PLUS_INF = replace(BALL_DUALGF_PLUS, step_norm="inf", safe_clearance=0.35)


class BallFamily(TaskFamily):
    """Circling, Clustering and Circling+Clustering."""

    name = "balls"
    network = "ball-gnn"
    # Pair terms learn the exclusion that ball-gnn does not (families/balls/pair_network.py).
    support_network = "ball-pair"
    planners = (
        "dualgf",
        "dualgf-wo-sup",
        "dualgf-fixed",
        "dualgf-plus",
        "targf-orca",
        "targf-sac",
        "heuristic-sac",
    )
    gym_ids: ClassVar[Mapping[str, str]] = {
        "circling": "dualgf/Circling-v0",
        "clustering": "dualgf/Clustering-v0",
        "circling-clustering": "dualgf/CirclingClustering-v0",
    }
    #: The Oracle (§5.3), and DualGF with the support field of hard balls smoothed exactly
    #: for isolated pairs (:mod:`dualgf.families.balls.exact`; the shipped target fields, same
    #: settings and episodes): what DualGF achieves when the support field has no learning
    #: error.
    references = ("oracle", "dualgf-pair-exact")
    figures = "dualgf.families.balls.figures"
    network_modules = ("dualgf.families.balls.networks", "dualgf.families.balls.pair_network")
    policy_features = "dualgf.families.balls.features:BallFeatures"
    curve_metrics = (("log_pl_final", "log PL (last step)"), ("cs", "CS"), ("acn", "ACN"))
    tables = (
        ("Ball Rearrangement: pseudo-likelihood (Fig. 5)", ("pl_final", "log_pl_final")),
        (
            "Ball Rearrangement: coverage and collisions (Fig. 5, Fig. 15)",
            ("cs", "acn", "sr", "sr_events"),
        ),
        ("Ball Rearrangement: start and time", ("log_pl_start", "ms_per_step")),
    )
    metric_titles: ClassVar[Mapping[str, str]] = {
        "pl_start": "PL (step 0)",
        "pl_final": "PL (last step)",
        "log_pl_start": "log PL (step 0)",
        "log_pl_final": "log PL (last step)",
        "cs": "CS",
        "acn": "ACN (ball pairs)",
        "sr": "SR (< 21 collisions: touching pairs per step)",
        "sr_events": "SR (< 21 collisions: contact events)",
        "ms_per_step": "ms per step",
    }
    metric_digits: ClassVar[Mapping[str, int]] = {
        "pl_start": 3,
        "pl_final": 3,
        "log_pl_start": 1,
        "log_pl_final": 1,
        "cs": 3,
        "acn": 3,
        "sr": 2,
        "sr_events": 2,
        "ms_per_step": 3,
    }
    #: App. D.2: the support field is trained on 30 balls and used on 21.
    support_any_count = True

    def shipped_field(self, task: str, kind: str, field_set: str = "state") -> str:
        """A target field per task; one support field for the family."""
        self.check_field_set(field_set)
        return f"{task}-target.safetensors" if kind == "target" else "balls-support.safetensors"

    def observation_bounds(self, info: TaskInfo) -> tuple[np.ndarray, np.ndarray]:
        """Positions in ``[-1, 1]``, class labels in ``[0, num_classes - 1]``."""
        low = np.full(info.layout.dim, -1.0, dtype=np.float32)
        high = np.full(info.layout.dim, 1.0, dtype=np.float32)
        labels = np.ones(info.layout.dim, dtype=bool)
        labels[info.layout.agent_columns] = False
        low[labels] = 0.0
        high[labels] = float(info.config["num_classes"]) - 1.0
        return low, high

    def field_task(self, task: str, kind: str) -> str:
        """Targets differ per task; the support field serves the family."""
        return task if kind == "target" else self.name

    def field_fits(self, field_layout: StateLayout, info: TaskInfo, kind: str) -> bool:
        """The support field reads any ball count; a target field its own count only."""
        from dualgf.families.balls.networks import parse_ball_layout

        if kind == "support":
            try:
                parse_ball_layout(field_layout)
            except InvalidInputError:
                return False
            return True
        return field_layout == info.layout

    def scene_arrays(self, scenes: Any, num_episodes: int, info: TaskInfo) -> dict[str, np.ndarray]:
        if isinstance(scenes, BallScene | Mapping):
            scenes = [scenes] * num_episodes
        elif not (isinstance(scenes, Sequence) and not isinstance(scenes, str) and scenes):
            raise DTypeError(
                f"a ball scene is a dualgf.families.balls.BallScene, a mapping with "
                f"'positions' and 'classes', or a non-empty list of them, got {scenes!r}"
            )
        elif num_episodes not in (1, len(scenes)):
            raise InvalidInputError("num_episodes must be 1 or len(scenes) when scenes are given")
        parsed = [s if isinstance(s, BallScene) else BallScene.from_mapping(s) for s in scenes]
        counts = {s.positions.shape[0] for s in parsed}
        if counts != {info.layout.objects}:
            raise InvalidInputError(
                f"task {info.name!r} has {info.layout.objects} balls per scene, got "
                f"{sorted(counts)}"
            )
        # The task's examples, and so its target fields, have this many balls of each class
        # (App. A.2: 3 × 7); a scene of another mix asks a field what it never saw.
        per_class = int(info.config["balls_per_class"])
        num_classes = int(info.config["num_classes"])
        for k, scene in enumerate(parsed):
            mix = np.bincount(scene.classes.astype(np.int64), minlength=num_classes)
            if mix.tolist() != [per_class] * num_classes:
                raise InvalidInputError(
                    f"scene {k} has {mix.tolist()} balls of classes 0..{num_classes - 1}; task "
                    f"{info.name!r} (its examples and target fields) has {per_class} of each"
                )
        return {
            "positions": np.ascontiguousarray(np.stack([s.positions for s in parsed])),
            "classes": np.ascontiguousarray(np.stack([s.classes for s in parsed])),
        }

    def collision_penalty(self, task: str) -> float:
        """The reference SAC's ``λ_col · r_col`` with ``r_col`` the collisions per ball
        (reference-environments §3: λ_col = 3 on Circling, 5 on the others): a colliding
        pair gives each of its two balls one, so ``2 λ_col / N`` per pair."""
        weight = BALL_COLLISION_WEIGHT[task]
        return 2.0 * weight / get_task(task).layout.objects

    def default_params(self, planner: str, task: str) -> Any:
        """Paper App. D.1 (Clustering): c′ = 8 and λ_0 ≥ 1; we use λ_0 = 1 on every ball
        task until a validation sweep chooses otherwise."""
        self.check_planner(planner)
        if planner == "targf-orca":
            return TarGFORCAParams()
        if planner in LEARNED_PLANNERS:
            return LearnedParams()
        if planner in PLUS_ABLATIONS:
            return plus_ablation(BALL_DUALGF_PLUS, planner)
        base = DualGFParams(lambda0=1.0, c_prime=8.0)
        rule = {"dualgf": "adaptive", "dualgf-fixed": "fixed", "dualgf-wo-sup": "zero"}[planner]
        return replace(base, rule=rule)

    def with_step_norm(self, planner: str, task: str, params: Any, step_norm: str) -> Any:
        """DualGF+ takes the settings chosen for the controller (``BALL_DUALGF_PLUS_INF``
        for ``"inf"``); the rest as every family's."""
        if planner in PLUS_ABLATIONS:
            return plus_ablation(
                BALL_DUALGF_PLUS_INF if step_norm == "inf" else BALL_DUALGF_PLUS, planner
            )
        return super().with_step_norm(planner, task, params, step_norm)

    def likelihoods(self, result: PlanResult) -> np.ndarray:
        """``(T + 1, B)``: the task's pseudo-likelihood of every state (App. B.1)."""
        t1, b, d = result.states.shape
        flat = np.ascontiguousarray(result.states.reshape(t1 * b, d))
        return _core.balls.likelihoods(result.task, flat).reshape(t1, b)

    def summarize(self, result: PlanResult) -> dict[str, float | None]:
        """PL at the first and last step (mean over episodes; App. B.1), the coverage score
        of the final states (App. B.2, lower is better), ACN (colliding ball pairs per
        step), SR (App. D.5: fewer collisions in an episode than there are balls) in two
        readings of a collision (``sr``: a touching pair at a step, each step counted;
        ``sr_events``: a contact event, a pair that touches and did not the step before), and
        ms per step."""
        pl = self.likelihoods(result)
        per_episode = result.collisions.sum(axis=0)
        final = np.ascontiguousarray(result.states[-1])
        return {
            "pl_start": float(pl[0].mean()),
            "pl_final": float(pl[-1].mean()),
            # Clustering's PL is a product of 42 unnormalised densities (reference code),
            # so its mean is dominated by the best episode: the mean log PL shows more.
            "log_pl_start": float(np.log(pl[0] + 1e-300).mean()),
            "log_pl_final": float(np.log(pl[-1] + 1e-300).mean()),
            "cs": float(_core.balls.coverage(result.task, final, coverage_reference(result.task))),
            "acn": float(result.collisions.mean()),
            "sr": float((per_episode < result.task_info.layout.objects).mean()),
            "sr_events": float(
                (result.contact_events.sum(axis=0) < result.task_info.layout.objects).mean()
            ),
            "episodes": float(result.num_episodes),
            "ms_per_step": result.ms_per_step(),
        }

    def reference_metrics(
        self, name: str, task: str, episodes: int, seed: int, horizon: int | None = None
    ) -> dict[str, float | None]:
        """The Oracle (§5.3): ``episodes`` target examples (drawn with ``seed``) with
        Gaussian noise of ``ORACLE_NOISE`` on every position, scored as final states."""
        from dualgf.examples import sample_target_examples

        if name != "oracle":
            return super().reference_metrics(name, task, episodes, seed, horizon)
        info = get_task(task)
        states = sample_target_examples(task, episodes, seed=seed).states.copy()
        rng = np.random.default_rng(seed)
        columns = info.layout.agent_columns
        states[:, columns] += rng.normal(0.0, ORACLE_NOISE, (episodes, columns.size))
        states = np.ascontiguousarray(states, dtype=np.float32)
        pl = _core.balls.likelihoods(task, states)
        return {
            "pl_final": float(pl.mean()),
            "log_pl_final": float(np.log(pl + 1e-300).mean()),
            "cs": float(_core.balls.coverage(task, states, coverage_reference(task))),
        }

    def reference_plan(self, name: str, task: str) -> ReferencePlan | None:
        """DualGF with the shipped target field and the pair-exact support field."""
        if name != "dualgf-pair-exact":
            return None
        from dualgf.families.balls.exact import PairSupportField
        from dualgf.shipped import shipped_field_path

        fields = (shipped_field_path(task, "target"), PairSupportField(task))
        return ReferencePlan("dualgf", fields, self.default_params("dualgf", task))

    def reference_settings(self, name: str, task: str) -> dict[str, Any]:
        if name == "dualgf-pair-exact":
            return {"params": repr(self.default_params("dualgf", task)), "support": "pair-exact"}
        return {}

    def positions(self, result: PlanResult) -> np.ndarray:
        """``(T + 1, B, N, 2)`` ball positions in metres."""
        info = result.task_info
        agent = info.layout.agent_part(result.states).astype(np.float64)
        return agent.reshape(*agent.shape[:-1], -1, 2) * info.position_scale

    def draw_scene(self, ax: Axes, scene: Mapping[str, np.ndarray], info: TaskInfo) -> None:
        from matplotlib.patches import Circle, Rectangle

        half = float(info.config["wall_bound"])
        radius = float(info.config["ball_radius"])
        ax.add_patch(Rectangle((-half, -half), 2 * half, 2 * half, fill=False, lw=2, color="k"))
        for (x, y), c in zip(scene["positions"], scene["classes"], strict=True):
            ax.add_patch(Circle((x, y), radius, color=CLASS_COLORS[int(c)], ec="k", lw=0.5))
        ax.set_xlim(-half - 0.01, half + 0.01)
        ax.set_ylim(-half - 0.01, half + 0.01)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])


#: The Ball Rearrangement family.
BALLS = BallFamily()
