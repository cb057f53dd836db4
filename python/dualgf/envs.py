"""Gymnasium environments over the Rust simulation, for every task family.

:class:`DualGFEnv` is one environment; :class:`DualGFVectorEnv` steps ``num_envs`` of them
in one Rust call (GIL released, no per-environment Python work). Environment ``i`` of a
vector env reset with ``seed=s`` behaves exactly as a single env reset with ``s + i``.
``NavigationEnv`` and ``NavigationVectorEnv`` are the same classes (their default task is
``navigation-dynamic``).

Observations are the normalised states of the task (float32, in ``[-1, 1]``); actions are
velocities of the agent part in m/s, scaled down to the family's speed limit.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from dualgf import _core
from dualgf._validation import ENV_BYTES, as_float32, check_count, check_memory, check_seed
from dualgf.errors import InvalidInputError, ShapeError
from dualgf.families import FAMILIES, get_family
from dualgf.tasks import TaskInfo, get_task

__all__ = ["GYM_IDS", "DualGFEnv", "DualGFVectorEnv", "NavigationEnv", "NavigationVectorEnv"]

_SEED_RANGE = 2**63


def task_spaces(info: TaskInfo) -> tuple[spaces.Box, spaces.Box]:
    """The observation space (normalised states) and action space (m/s) of a task."""
    low, high = get_family(info.family).observation_bounds(info)
    obs = spaces.Box(low, high, dtype=np.float32)
    act = spaces.Box(-info.v_max, info.v_max, shape=(info.layout.agent_dim,), dtype=np.float32)
    return obs, act


class DualGFEnv(gym.Env[np.ndarray, np.ndarray]):
    """One environment of any task (``dualgf.TASKS``).

    Args:
        task: the task name.
        render_mode: ``None`` or ``"rgb_array"`` (Navigation: the core's ``64 × 64 × 3``
            picture of App. D.4 with the agent, :mod:`dualgf.families.navigation.images`;
            the other families: a matplotlib drawing).

    ``reset(options={"scene": ...})`` starts from a given scene of the task's family
    (Navigation: ``agent``, ``goal``, ``obstacles`` rows ``[x, y, yaw, side]``, metres).
    ``info`` carries ``collisions`` (pairs that touched during the step) and ``elapsed``
    (steps in the episode).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, task: str = "navigation-dynamic", render_mode: str | None = None) -> None:
        self.task_info = get_task(task)
        self.family = get_family(self.task_info.family)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InvalidInputError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.observation_space, self.action_space = task_spaces(self.task_info)
        self._core = _core.VecEnv(task, 1, 0)
        self._seeded = False

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if seed is not None:
            seed = check_seed(seed)
        super().reset(seed=seed)
        if seed is None and not self._seeded:
            # Gymnasium's convention: an unseeded first reset draws fresh entropy.
            seed = int(self.np_random.integers(_SEED_RANGE))
        self._seeded = True
        seeds = None if seed is None else [seed]
        if options and "scene" in options:
            arrays = self.family.scene_arrays(options["scene"], 1, self.task_info)
            states = self._core.reset_to_scenes(arrays, seeds)
        else:
            states = self._core.reset(seeds)
        return states[0], {"elapsed": 0}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        actions = as_float32(action, "action", (self.task_info.layout.agent_dim,))[None]
        states, rewards, collisions, terminated, truncated = self._core.step(actions)
        info = {"collisions": int(collisions[0]), "elapsed": int(self._core.elapsed[0])}
        return states[0], float(rewards[0]), bool(terminated[0]), bool(truncated[0]), info

    def scene(self) -> dict[str, np.ndarray]:
        """The current scene in SI units (Navigation: ``agent``, ``goal``, ``obstacles``
        (n, 4), metres)."""
        return self.family.one_scene(self._core.scenes(), 0)

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        scene = self.scene()
        picture = self.family.picture(scene, self.task_info)
        if picture is not None:
            return picture
        from dualgf.plotting import render_scene_rgb

        return render_scene_rgb(scene, self.task_info)


class DualGFVectorEnv(VectorEnv):
    """``num_envs`` environments of one task stepped together in Rust.

    Follows Gymnasium's next-step autoreset: after an episode ends, the next ``step`` resets
    that environment (its action is ignored) and returns the first state of the new
    episode with reward 0.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": [],
    }

    def __init__(self, task: str = "navigation-dynamic", num_envs: int = 1) -> None:
        self.task_info = get_task(task)
        self.family = get_family(self.task_info.family)
        self.num_envs = check_count(num_envs, "num_envs")
        check_memory(
            f"{self.num_envs} environments of {task!r}",
            self.num_envs * ENV_BYTES,
            "step fewer environments together",
        )
        self.single_observation_space, self.single_action_space = task_spaces(self.task_info)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._core = _core.VecEnv(task, self.num_envs, 0)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._seeded = False

    def _seeds(self, seed: int | Sequence[int] | None) -> list[int] | None:
        if seed is None:
            if self._seeded:
                return None
            base = int(self.np_random.integers(_SEED_RANGE))
            return [base + i for i in range(self.num_envs)]
        if isinstance(seed, Sequence) and not isinstance(seed, str):
            if len(seed) != self.num_envs:
                raise ShapeError(f"seed: expected {self.num_envs} seeds, got {len(seed)}")
            return [check_seed(s, f"seed[{i}]") for i, s in enumerate(seed)]
        base = check_seed(seed)
        return [check_seed(base + i, "seed + num_envs - 1") for i in range(self.num_envs)]

    def reset(
        self,
        *,
        seed: int | Sequence[int] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        seeds = self._seeds(seed)
        if seeds is not None:
            self._np_random, self._np_random_seed = gym.utils.seeding.np_random(seeds[0])
        self._seeded = True
        if options and "scene" in options:
            arrays = self.family.scene_arrays(options["scene"], self.num_envs, self.task_info)
            states = self._core.reset_to_scenes(arrays, seeds)
        else:
            states = self._core.reset(seeds)
        self._autoreset[:] = False
        return states, {}

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        shape = (self.num_envs, self.task_info.layout.agent_dim)
        actions = as_float32(actions, "actions", shape)
        resetting = self._autoreset.copy()
        if resetting.any():
            self._core.reset(None, resetting.tolist())
        active = None if not resetting.any() else (~resetting).tolist()
        states, rewards, collisions, terminated, truncated = self._core.step(actions, active)
        self._autoreset = terminated | truncated
        info = {"collisions": collisions, "elapsed": self._core.elapsed}
        return states, rewards.astype(np.float64), terminated, truncated, info

    def scenes(self) -> dict[str, np.ndarray]:
        """The current scenes as the family's arrays, batch first (Navigation: ``agents``
        (B, 2), ``goals`` (B, 2), ``obstacles`` (B, n, 4), metres)."""
        return self._core.scenes()


#: The Navigation classes of earlier versions: the same, generic classes.
NavigationEnv = DualGFEnv
NavigationVectorEnv = DualGFVectorEnv

#: Gymnasium ids of the tasks, for ``gymnasium.make`` (registered on import).
GYM_IDS: dict[str, str] = {
    task: gym_id for family in FAMILIES.values() for task, gym_id in family.gym_ids.items()
}

for _task, _id in GYM_IDS.items():
    if _id not in gym.registry:
        gym.register(
            id=_id,
            entry_point="dualgf.envs:DualGFEnv",
            vector_entry_point="dualgf.envs:DualGFVectorEnv",
            kwargs={"task": _task},
        )
