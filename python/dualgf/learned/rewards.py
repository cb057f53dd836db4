"""Training rewards of the learned baselines, computed from a batch of transitions.

* :class:`TaskReward`: RL(SAC) (paper App. C.5): the ground-truth task reward minus a
  collision penalty.
* :class:`TarGFReward`: TarGF(SAC) (App. C.3): the likelihood increment estimated with the
  target score at t = 0.01, ``⟨s'_a − s_a, g_tar(s)⟩`` (the reference code's
  ``densityIncre``), normalised by a running mean and std as the reference code does, minus
  a collision penalty.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from dualgf._validation import check_float

from .vec_env import Transitions

__all__ = ["COLLISION_PENALTY", "RunningStats", "TarGFReward", "TaskReward"]

#: Reward subtracted per collision pair and step. Ours: the task reward is at most 1 per
#: step (a Gaussian of the distance to the goal), so one collision costs a step at the goal.
#: The reference code uses 3–5 per ball for its (normalised) TarGF reward.
COLLISION_PENALTY: float = 1.0


class TaskReward:
    """``r − penalty · collisions``: RL(SAC)'s reward."""

    def __init__(self, collision_penalty: float = COLLISION_PENALTY) -> None:
        self.collision_penalty = check_float(
            "collision_penalty",
            collision_penalty,
            low=0.0,
            high=float("inf"),
            low_open=False,
            high_open=True,
        )

    def __call__(self, batch: Transitions) -> np.ndarray:
        penalty = self.collision_penalty * batch.collisions.astype(np.float32)
        return (batch.rewards - penalty).astype(np.float32)


class RunningStats:
    """Mean and variance of every value seen so far (Chan et al.'s parallel update)."""

    def __init__(self) -> None:
        self.count = 0
        self.mean = 0.0
        self.m2 = 0.0

    def update(self, values: np.ndarray) -> None:
        n = values.size
        if n == 0:
            return
        mean = float(values.mean())
        m2 = float(((values - mean) ** 2).sum())
        total = self.count + n
        delta = mean - self.mean
        self.mean += delta * n / total
        self.m2 += m2 + delta * delta * self.count * n / total
        self.count = total

    @property
    def std(self) -> float:
        return float(np.sqrt(self.m2 / self.count)) if self.count > 1 else 1.0


class TarGFReward:
    """TarGF(SAC)'s reward: the normalised likelihood increment minus a collision penalty.

    Args:
        target: the target field, ``float32 (B, d) -> (B, d_a)`` at t = 0.01.
        agent_dim: d_a (the agent part leads the state).
        collision_penalty: reward subtracted per collision pair and step.
    """

    def __init__(
        self,
        target: Callable[[np.ndarray], np.ndarray],
        agent_dim: int,
        collision_penalty: float = COLLISION_PENALTY,
    ) -> None:
        self.target = target
        self.agent_dim = agent_dim
        self.collision_penalty = check_float(
            "collision_penalty",
            collision_penalty,
            low=0.0,
            high=float("inf"),
            low_open=False,
            high_open=True,
        )
        self.stats = RunningStats()

    def state(self) -> dict[str, float]:
        """The running statistics, for a checkpoint."""
        return {"count": self.stats.count, "mean": self.stats.mean, "m2": self.stats.m2}

    def load_state(self, state: dict[str, float]) -> None:
        """Restores :meth:`state`."""
        self.stats.count = int(state["count"])
        self.stats.mean = float(state["mean"])
        self.stats.m2 = float(state["m2"])

    def __call__(self, batch: Transitions) -> np.ndarray:
        da = self.agent_dim
        score = self.target(np.ascontiguousarray(batch.states, dtype=np.float32))
        moved = batch.next_states[:, :da] - batch.states[:, :da]
        increment = np.einsum("ij,ij->i", moved, score)
        self.stats.update(increment)
        normalised = (increment - self.stats.mean) / (self.stats.std + 1e-8)
        penalty = self.collision_penalty * batch.collisions.astype(np.float32)
        return (normalised - penalty).astype(np.float32)
