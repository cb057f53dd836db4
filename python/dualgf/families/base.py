"""What every task family provides."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np

from dualgf.errors import InvalidInputError, UnsupportedError
from dualgf.layout import StateLayout
from dualgf.planners import DualGFParams, DualGFPlusParams
from dualgf.tasks import TaskInfo, tasks_of

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from dualgf.planning import PlanResult

__all__ = ["ReferencePlan", "TaskFamily"]


@dataclass(frozen=True)
class ReferencePlan:
    """A reference row that plans: ``planner`` with ``fields`` (as :func:`dualgf.plan` takes
    them) and ``params``, on the evaluation's episodes."""

    planner: str
    fields: Any
    params: Any


class TaskFamily(ABC):
    """A task family: its tasks, scenes, score network, planners, metrics and pictures.

    Attributes:
        name: the family's name (as the Rust core names it).
        network: the score network's name in :data:`dualgf.fields.NETWORKS`.
        support_network: the support field's network, if it differs (``network_for``).
        planners: the planners of :data:`dualgf.planners.PLANNERS` that serve it.
        gym_ids: Gymnasium id of each task.
        support_any_count: whether the support field accepts any object count.
        tables, metric_titles, metric_digits: what ``dualgf eval`` writes.
    """

    name: str
    network: str
    support_network: str | None = None
    planners: tuple[str, ...]
    gym_ids: Mapping[str, str]
    support_any_count: bool = False
    #: The sets of fields that ship (``"state"``; Navigation also ``"image"``, App. D.4).
    field_sets: tuple[str, ...] = ("state",)
    #: The networks of each field set but ``"state"`` (a planner of that set refuses others).
    field_set_networks: Mapping[str, tuple[str, ...]] = MappingProxyType({})
    #: Reference rows of the evaluation that are not planners (Ball Rearrangement's Oracle).
    references: tuple[str, ...] = ()
    #: ``(title, metrics)`` of the evaluation tables.
    tables: tuple[tuple[str, tuple[str, ...]], ...] = ()
    #: Column title and decimals of each metric.
    metric_titles: Mapping[str, str] = MappingProxyType({})
    metric_digits: Mapping[str, int] = MappingProxyType({})
    #: The modules that register the family's score networks (``dualgf.fields.NETWORKS``
    #: imports them when it is first read).
    network_modules: tuple[str, ...] = ()
    #: The module of the family's pictures (``dualgf figures``, ``plan --out``), named, not
    #: imported: it plans, a layer above the family. It has ``plot_plan(result, target,
    #: support, path, **options)`` and ``make_figures(out, seed=...)``.
    figures: str = ""
    #: The learned baselines' SB3 features extractor, ``"module:class"`` (the family's
    #: ``features.py``; it needs Stable-Baselines3, a layer above the family).
    policy_features: str = ""
    #: Target and support examples GAIL's discriminators and RCE's classifier read
    #: (``dualgf.learned.methods``; ours: Navigation's counts, 100 000 and 200 000).
    learned_example_counts: Mapping[str, int] = MappingProxyType(
        {"target": 100_000, "support": 200_000}
    )
    #: The paper's numbers for the evaluation tables, written beside ours by ``dualgf eval
    #: --pages``: ``planner -> (the paper's name, {(task, metric): (mean, std)})``.
    paper_results: Mapping[str, tuple[str, Mapping[tuple[str, str], tuple[float, float]]]] = (
        MappingProxyType({})
    )
    #: A learned baseline's learning curve: ``(summary key, title)`` per panel.
    curve_metrics: tuple[tuple[str, str], ...] = ()

    @property
    def tasks(self) -> tuple[str, ...]:
        """The family's tasks, in the paper's order."""
        return tasks_of(self.name)

    def check_planner(self, planner: str) -> None:
        """Refuses a planner that does not serve this family."""
        if planner not in self.planners:
            raise UnsupportedError(
                f"planner {planner!r} does not serve the {self.name!r} family; its planners: "
                f"{', '.join(self.planners)}"
            )

    def network_for(self, kind: str) -> str:
        """The score network of a field of ``kind`` (``'target'`` or ``'support'``)."""
        if kind == "support" and self.support_network is not None:
            return self.support_network
        return self.network

    def shipped_field(self, task: str, kind: str, field_set: str = "state") -> str:
        """File name of the field of ``kind`` that ships for ``task`` in ``field_set`` (one
        of :attr:`field_sets`: ``"state"``, the fields over states; ``"image"``, the fields
        over pictures of the scene, App. D.4)."""
        self.check_field_set(field_set)
        middle = "" if field_set == "state" else f"{field_set}-"
        return f"{self.name}-{middle}{kind}.safetensors"

    def picture(self, scene: Mapping[str, np.ndarray], info: TaskInfo) -> np.ndarray | None:
        """The scene (as :meth:`one_scene` gives it) as an RGB uint8 image drawn by the core,
        where the family has one (the Gymnasium envs' ``render``); ``None``: matplotlib draws
        :meth:`draw_scene` instead."""
        return None

    def check_field_set(self, field_set: str) -> None:
        """Refuses a field set the family does not ship."""
        if field_set not in self.field_sets:
            raise UnsupportedError(
                f"the {self.name!r} family ships no {field_set!r} fields; its field sets: "
                f"{', '.join(self.field_sets)}"
            )

    def observation_bounds(self, info: TaskInfo) -> tuple[np.ndarray, np.ndarray]:
        """Per-entry bounds of a state: ``[-1, 1]`` (normalised units) by default."""
        dim = info.layout.dim
        return np.full(dim, -1.0, dtype=np.float32), np.full(dim, 1.0, dtype=np.float32)

    def field_task(self, task: str, kind: str) -> str:
        """The task name a field of ``kind`` trained on ``task``'s examples records: the
        family's name where its tasks share that field."""
        return self.name

    def field_fits(self, field_layout: StateLayout, info: TaskInfo, kind: str) -> bool:
        """Whether a field made for ``field_layout`` reads ``info``'s states."""
        return field_layout == info.layout

    def exact_fields(self, task: str) -> tuple[Any, Any]:
        """The exact ``(target, support)`` fields of the task's scenes (App. D.8), where
        the family can compute them from a state's geometry."""
        raise UnsupportedError(f"the {self.name!r} family has no exact fields")

    @abstractmethod
    def scene_arrays(self, scenes: Any, num_episodes: int, info: TaskInfo) -> dict[str, np.ndarray]:
        """User scenes as the core's scene arrays (batch first), checked."""

    def reference_plan(self, name: str, task: str) -> ReferencePlan | None:
        """How reference row ``name`` (one of :attr:`references`) plans, for a row that
        plans on the evaluation's episodes; ``None`` for a row that does not
        (:meth:`reference_metrics`)."""
        return None

    def reference_metrics(
        self, name: str, task: str, episodes: int, seed: int, horizon: int | None = None
    ) -> dict[str, float | None]:
        """The metrics of reference row ``name`` that does not plan (the balls' Oracle)."""
        raise UnsupportedError(f"the {self.name!r} family has no reference {name!r}")

    def reference_settings(self, name: str, task: str) -> dict[str, Any]:
        """What reference row ``name``'s result depends on besides its seed (a finished
        run is reused only while these stay the same)."""
        return {}

    @abstractmethod
    def default_params(self, planner: str, task: str) -> Any:
        """The default settings of ``planner`` on ``task``."""

    def with_step_norm(self, planner: str, task: str, params: Any, step_norm: str) -> Any:
        """``params`` (``planner``'s defaults on ``task``) with the controller ``step_norm``
        where the planner takes it: DualGF always, DualGF+ without its escape and with a
        per-object barrier (or none); other settings are returned as they are. A family
        whose settings were chosen per controller overrides this."""
        if isinstance(params, DualGFParams) or (
            isinstance(params, DualGFPlusParams) and params.takes_step_norm_inf
        ):
            return replace(params, step_norm=step_norm)
        return params

    @abstractmethod
    def summarize(self, result: PlanResult) -> dict[str, float | None]:
        """The family's metrics of a batch of episodes."""

    @abstractmethod
    def positions(self, result: PlanResult) -> np.ndarray:
        """Positions of the moving parts in metres, ``(T + 1, B, ..., 2)``."""

    @abstractmethod
    def draw_scene(self, ax: Axes, scene: Mapping[str, np.ndarray], info: TaskInfo) -> None:
        """Draws one scene (as :meth:`one_scene` gives it, SI units)."""

    def collision_penalty(self, task: str) -> float:
        """The learned baselines' training reward subtracted per collision the environment
        reports, per step (``dualgf.learned.rewards``)."""
        raise UnsupportedError(f"the {self.name!r} family has no learned baselines")

    def goals(self, result: PlanResult) -> np.ndarray:
        """Goal positions in metres ``(T + 1, B, 2)``, for families with a goal state."""
        raise UnsupportedError(f"the {self.name!r} family has no goal state")

    def one_scene(self, batch: Mapping[str, np.ndarray], index: int) -> dict[str, np.ndarray]:
        """Episode ``index``'s scene, from a batch of scene arrays."""
        if not 0 <= index < len(next(iter(batch.values()))):
            raise InvalidInputError(f"no episode {index} in this batch")
        return {k: np.asarray(v)[index] for k, v in batch.items()}
