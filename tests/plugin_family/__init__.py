"""A test-only family's Python slice, laid out as ``docs/guides/adding-a-family.md`` says:
the plug-in (this module: a ``TaskFamily``) and its score network (``networks.py``,
registered by name and listed in ``network_modules``), registered by one line
(``register_family("rail", "plugin_family:RAIL")``, ``tests/test_plugin_family.py``).

Its Rust slice, the ``rail`` family, is ``crates/dualgf-core/tests/toy_family.rs``; the
compiled module does not hold it, so the test stands in for its line of ``family_table!``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from dualgf.families.base import TaskFamily


class RailFamily(TaskFamily):
    """One disc on a rail, its goal as the condition."""

    name = "rail"
    network = "rail-mlp"
    planners = ("dualgf",)
    gym_ids: ClassVar[Mapping[str, str]] = {"rail-reach": "dualgf/RailReach-v0"}
    network_modules = ("plugin_family.networks",)

    def scene_arrays(self, scenes: Any, num_episodes: int, info: Any) -> dict[str, np.ndarray]:
        discs = np.asarray(scenes["discs"], np.float32).reshape(num_episodes)
        goals = np.asarray(scenes["goals"], np.float32).reshape(num_episodes)
        return {"discs": discs, "goals": goals}

    def default_params(self, planner: str, task: str) -> Any:
        from dualgf.planners import DualGFParams

        return DualGFParams()

    def summarize(self, result: Any) -> dict[str, float | None]:
        return {}

    def positions(self, result: Any) -> np.ndarray:
        return result.states[..., :1]

    def draw_scene(self, ax: Any, scene: Mapping[str, np.ndarray], info: Any) -> None:
        ax.plot(scene["goals"], [0.0], "x")


RAIL = RailFamily()
