"""How close learned Navigation fields are to the exact ones (App. D.8), by clearance band.

The held-out states are free states of layouts no field was trained on: agents uniform over
the free space (support examples drawn with :data:`HELD_OUT_SEED`) and agents near their
goal (target examples with the same seed), so that every band below is populated. For each
field and band it reports the mean cosine between the learned and the exact score, the
median relative error ``‖learned − exact‖ / ‖exact‖`` and the median magnitude ratio
``‖learned‖ / ‖exact‖``; and, per field, its median magnitude in the open as a fraction of
its median magnitude at a wall (the exact support field's is about 0.1 %).

Run: ``dualgf field-quality [--target T.safetensors] [--support S.safetensors]``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from dualgf._validation import check_count
from dualgf.examples import sample_support_examples, sample_target_examples
from dualgf.families.navigation.exact import clearance, exact_fields
from dualgf.tasks import get_task

__all__ = ["BANDS", "HELD_OUT_SEED", "FieldQuality", "held_out_states", "measure_field_quality"]

#: Seed of the held-out layouts (ours: far from the training seeds 0 and 1 and from the
#: evaluation's initial states).
HELD_OUT_SEED = 7_000_000

#: ``(name, test)`` of each band; the test takes the clearance and the distance to the goal,
#: both in metres. The open, near-obstacle and near-goal bands are the issue's; 0.01–0.03 m
#: is where the support field turns the agent away from an obstacle.
BANDS: tuple[tuple[str, Callable[[np.ndarray, np.ndarray], np.ndarray]], ...] = (
    ("near an obstacle (< 0.01 m)", lambda c, g: c < 0.01),
    ("0.01–0.03 m from an obstacle", lambda c, g: (c >= 0.01) & (c <= 0.03)),
    ("in the open (> 0.03 m)", lambda c, g: c > 0.03),
    ("near the goal (< 0.02 m)", lambda c, g: g < 0.02),
)


@dataclass(frozen=True)
class BandQuality:
    """One field's agreement with the exact field over one band of states."""

    band: str
    states: int
    cosine: float
    relative_error: float
    magnitude_ratio: float
    learned_magnitude: float
    exact_magnitude: float


@dataclass(frozen=True)
class FieldQuality:
    """Per band agreement of one field, and its open-to-wall magnitude ratio."""

    kind: str
    bands: tuple[BandQuality, ...]
    open_over_wall_learned: float
    open_over_wall_exact: float

    def markdown(self) -> str:
        """The field's rows as a markdown table ("–" where a band holds no state)."""

        def percent(value: float) -> str:
            return f"{value:.2%}" if np.isfinite(value) else "–"

        lines = [
            f"**{self.kind} field** (open / wall magnitude: learned "
            f"{percent(self.open_over_wall_learned)}, exact "
            f"{percent(self.open_over_wall_exact)})",
            "",
            "| band | states | cosine | relative error | ‖learned‖ / ‖exact‖ "
            "| ‖learned‖ | ‖exact‖ |",
            "|---|---|---|---|---|---|---|",
        ]
        for b in self.bands:
            if b.states == 0:
                lines.append(f"| {b.band} | 0 | – | – | – | – | – |")
                continue
            lines.append(
                f"| {b.band} | {b.states} | {b.cosine:.3f} | {b.relative_error:.3f} | "
                f"{b.magnitude_ratio:.2f} | {b.learned_magnitude:.3g} | {b.exact_magnitude:.3g} |"
            )
        return "\n".join(lines)


def held_out_states(
    uniform: int = 8000, near_goal: int = 2000, seed: int = HELD_OUT_SEED
) -> np.ndarray:
    """``(uniform + near_goal, 24)`` held-out free states (see the module docstring)."""
    uniform = check_count(uniform, "uniform states")
    near_goal = check_count(near_goal, "near-goal states")
    layouts = max(1, -(-uniform // 200))
    support = sample_support_examples(num_layouts=layouts, per_layout=200, seed=seed).states
    target = sample_target_examples(count=near_goal, seed=seed).states
    return np.ascontiguousarray(np.concatenate([support[:uniform], target]), dtype=np.float32)


def _band_quality(name: str, learned: np.ndarray, exact: np.ndarray) -> BandQuality:
    """The agreement over one band; NaN entries (printed "–") when the band is empty."""
    if len(learned) == 0:
        nan = float("nan")
        return BandQuality(name, 0, nan, nan, nan, nan, nan)
    nl = np.linalg.norm(learned, axis=1)
    ne = np.linalg.norm(exact, axis=1)
    tiny = np.finfo(np.float32).tiny
    cosine = (learned * exact).sum(axis=1) / np.maximum(nl * ne, tiny)
    rel = np.linalg.norm(learned - exact, axis=1) / np.maximum(ne, tiny)
    return BandQuality(
        band=name,
        states=len(learned),
        cosine=float(cosine.mean()),
        relative_error=float(np.median(rel)),
        magnitude_ratio=float(np.median(nl / np.maximum(ne, tiny))),
        learned_magnitude=float(np.median(nl)),
        exact_magnitude=float(np.median(ne)),
    )


def measure_field_quality(
    fields: Sequence[Callable[[np.ndarray], np.ndarray]],
    states: np.ndarray | None = None,
    batch: int = 4096,
) -> list[FieldQuality]:
    """Compares ``fields = (target, support)`` with the exact fields on ``states``
    (default :func:`held_out_states`)."""
    states = held_out_states() if states is None else np.ascontiguousarray(states, np.float32)
    clear = clearance(states)
    scale = get_task("navigation-dynamic").position_scale
    to_goal = np.linalg.norm(states[:, :2] - states[:, 2:4], axis=1) * scale
    report = []
    for kind, field, exact in zip(("target", "support"), fields, exact_fields(), strict=True):
        learned = np.concatenate(
            [field(states[i : i + batch]) for i in range(0, len(states), batch)]
        )
        truth = np.concatenate([exact(states[i : i + batch]) for i in range(0, len(states), batch)])
        bands = tuple(
            _band_quality(name, learned[test(clear, to_goal)], truth[test(clear, to_goal)])
            for name, test in BANDS
        )
        wall, open_ = bands[0], bands[2]
        report.append(
            FieldQuality(
                kind=kind,
                bands=bands,
                open_over_wall_learned=open_.learned_magnitude / wall.learned_magnitude,
                open_over_wall_exact=open_.exact_magnitude / wall.exact_magnitude,
            )
        )
    return report
