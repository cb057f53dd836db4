"""The batched Rust environment with Stable-Baselines3's ``VecEnv`` face.

SB3 does not take Gymnasium's ``VectorEnv`` (its ``_patch_env`` refuses it), so
:class:`RustVecEnv` implements SB3's own interface over ``dualgf._core.VecEnv``: one Rust
call steps every environment (GIL released), an episode that ends is reset in the same step
with its last observation in ``info["terminal_observation"]`` and a time limit marked by
``info["TimeLimit.truncated"]`` (SB3's replay buffer bootstraps through it).

Two hooks make one class serve every method:

* ``reward``: a :class:`RewardFn` computes the training reward from the transition batch
  (the task reward with a collision penalty, TarGF's likelihood increment, ...); by default
  the environment's task reward.
* ``base_action``: an :class:`BaseAction` adds a base command to the policy's action (the
  residual policy of TarGF(SAC)); the environment then clips the sum to its speed limit.

Episode ``k`` (counting resets in order: the first ``num_envs`` at :meth:`reset`, then one per
finished episode) starts from seed ``seed + k``, so a run is reproducible from its seed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvObs, VecEnvStepReturn

from dualgf import _core
from dualgf._validation import check_count, check_seed
from dualgf.envs import task_spaces
from dualgf.errors import UnsupportedError
from dualgf.tasks import TaskInfo, get_task

__all__ = ["BaseAction", "RewardFn", "RustVecEnv", "Transitions"]


class Transitions:
    """One batched step: ``states`` (B, d) before; ``actions`` (B, d_a) the commands sent
    (m/s, base action included, one entry per column of the layout's agent part);
    ``next_states`` (B, d) after (before any reset); the task's ``rewards`` (B,) and
    ``collisions`` (B,) pairs touched."""

    __slots__ = ("actions", "collisions", "next_states", "rewards", "states")

    def __init__(
        self,
        states: np.ndarray,
        actions: np.ndarray,
        next_states: np.ndarray,
        rewards: np.ndarray,
        collisions: np.ndarray,
    ) -> None:
        self.states = states
        self.actions = actions
        self.next_states = next_states
        self.rewards = rewards
        self.collisions = collisions


class RewardFn(Protocol):
    """Training reward of a batch of transitions, ``(B,)`` float32."""

    def __call__(self, batch: Transitions) -> np.ndarray: ...


class BaseAction(Protocol):
    """A base command ``(B, a)`` in m/s for the states ``(B, d)``, added to the policy's."""

    def __call__(self, states: np.ndarray) -> np.ndarray: ...


class RustVecEnv(VecEnv):
    """``num_envs`` environments of ``task`` for SB3 (see the module docstring).

    Args:
        task: the task name.
        num_envs: environments stepped together.
        seed: seed of the first episode; later episodes take the following seeds.
        reward: the training reward (default: the task's reward).
        base_action: a base command added to the policy's action (default: none).
    """

    def __init__(
        self,
        task: str,
        num_envs: int,
        *,
        seed: int = 0,
        reward: RewardFn | None = None,
        base_action: BaseAction | None = None,
    ) -> None:
        self.task_info: TaskInfo = get_task(task)
        observation_space, action_space = task_spaces(self.task_info)
        self.render_mode = None
        super().__init__(check_count(num_envs, "num_envs"), observation_space, action_space)
        self._core = _core.VecEnv(task, self.num_envs, 0)
        self._next_seed = check_seed(seed)
        self._reward = reward
        self._base_action = base_action
        self._states: np.ndarray | None = None
        self._actions: np.ndarray | None = None
        self._returns = np.zeros(self.num_envs)
        self._lengths = np.zeros(self.num_envs, dtype=np.int64)

    # -- seeds --------------------------------------------------------------------
    def _take_seeds(self, count: int) -> list[int]:
        seeds = [check_seed(self._next_seed + k, "episode seed") for k in range(count)]
        self._next_seed += count
        return seeds

    @property
    def reward(self) -> RewardFn | None:
        """The training reward (``None``: the task's)."""
        return self._reward

    @property
    def next_seed(self) -> int:
        """The seed the next episode will start from."""
        return self._next_seed

    def restart_episodes(self, next_seed: int) -> None:
        """Restarts the episode seeds at ``next_seed`` (a resumed run's saved one; applied at
        the next reset)."""
        self._next_seed = check_seed(next_seed)

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """SB3's hook, which a model calls with its own seed when it is built: the episode
        seeds stay where the constructor put them (a run's training seeds,
        ``dualgf.learned.training.TRAINING_SEED`` on). Taking SB3's seed would start the
        training episodes at seed 0, the evaluation's first episodes (and, in Room
        Rearrangement, the test starts themselves)."""
        return [None] * self.num_envs

    # -- the SB3 interface ----------------------------------------------------------
    def reset(self) -> VecEnvObs:
        self._states = self._core.reset(self._take_seeds(self.num_envs))
        self._returns[:] = 0.0
        self._lengths[:] = 0
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self._states.copy()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.float32).reshape(
            self.num_envs, self.action_space.shape[0]
        )

    def step_wait(self) -> VecEnvStepReturn:
        if self._states is None or self._actions is None:
            raise RuntimeError("call reset() and step_async() before step_wait()")
        states, policy_actions = self._states, self._actions
        if self._base_action is not None:
            policy_actions = policy_actions + self._base_action(states)
        commands = np.ascontiguousarray(policy_actions, dtype=np.float32)
        next_states, task_rewards, collisions, terminated, truncated = self._core.step(commands)
        batch = Transitions(states, commands, next_states, task_rewards, collisions)
        rewards = task_rewards if self._reward is None else self._reward(batch)
        rewards = np.asarray(rewards, dtype=np.float32)
        self._returns += task_rewards
        self._lengths += 1
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [
            {"collisions": int(c), "task_reward": float(r)}
            for c, r in zip(collisions, task_rewards, strict=True)
        ]
        if dones.any():
            ended = np.flatnonzero(dones)
            for i in ended:
                infos[i]["terminal_observation"] = next_states[i].copy()
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
                infos[i]["episode"] = {"r": float(self._returns[i]), "l": int(self._lengths[i])}
            seeds = [0] * self.num_envs
            for i, s in zip(ended, self._take_seeds(len(ended)), strict=True):
                seeds[i] = s
            next_states = self._core.reset(seeds, dones.tolist())
            self._returns[ended] = 0.0
            self._lengths[ended] = 0
        self._states = next_states
        return next_states.copy(), rewards, dones, infos

    def close(self) -> None:
        self._states = None

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **kwargs: Any
    ) -> list[Any]:
        raise UnsupportedError(f"RustVecEnv has no per-environment method {method_name!r}")

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False] * len(self._get_indices(indices))

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None] * self.num_envs
