"""Training rewards of the learned baselines, computed from a batch of transitions.

* :class:`TaskReward`: RL(SAC) (paper App. C.5): the ground-truth task reward minus a
  collision penalty.
* :class:`TarGFReward`: TarGF(SAC) (App. C.3): the likelihood increment estimated with the
  target score at t = 0.01, ``⟨s'_a − s_a, g_tar(s)⟩`` (the reference code's
  ``densityIncre``), normalised by a running mean and std as the reference code does, minus
  a collision penalty.
* :class:`PseudoLikelihoodReward`: Heuristic(SAC) (App. D.9): the same recipe with the
  task's hand-made pseudo-likelihood (App. B.1) in place of the learned field: the
  increment ``F(s') − F(s)`` (the reference EbOR environment's reward), normalised by a
  running mean and std, minus a collision penalty.

Each collision penalty is per collision the environment reports (Navigation: bodies
touched; balls: ball pairs), as the task family sets it
(:meth:`dualgf.families.TaskFamily.collision_penalty`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from dualgf import _core
from dualgf._validation import check_float
from dualgf.layout import StateLayout

from .vec_env import Transitions

__all__ = [
    "COLLISION_PENALTY",
    "PseudoLikelihoodReward",
    "RunningStats",
    "TarGFReward",
    "TaskReward",
]

#: Default reward subtracted per collision and step (Navigation's; see
#: :meth:`dualgf.families.TaskFamily.collision_penalty`).
COLLISION_PENALTY: float = 1.0


def _check_penalty(value: float) -> float:
    return check_float(
        "collision_penalty", value, low=0.0, high=float("inf"), low_open=False, high_open=True
    )


class TaskReward:
    """``r − penalty · collisions``: RL(SAC)'s reward."""

    def __init__(self, collision_penalty: float = COLLISION_PENALTY) -> None:
        self.collision_penalty = _check_penalty(collision_penalty)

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


class _NormalisedIncrement:
    """A per-transition increment, normalised by its running mean and std, minus a
    collision penalty; the running statistics travel with a checkpoint."""

    def __init__(self, collision_penalty: float) -> None:
        self.collision_penalty = _check_penalty(collision_penalty)
        self.stats = RunningStats()

    def state(self) -> dict[str, float]:
        """The running statistics, for a checkpoint."""
        return {"count": self.stats.count, "mean": self.stats.mean, "m2": self.stats.m2}

    def load_state(self, state: dict[str, float]) -> None:
        """Restores :meth:`state`."""
        self.stats.count = int(state["count"])
        self.stats.mean = float(state["mean"])
        self.stats.m2 = float(state["m2"])

    def increment(self, batch: Transitions) -> np.ndarray:
        raise NotImplementedError

    def __call__(self, batch: Transitions) -> np.ndarray:
        increment = self.increment(batch)
        self.stats.update(increment)
        normalised = (increment - self.stats.mean) / (self.stats.std + 1e-8)
        penalty = self.collision_penalty * batch.collisions.astype(np.float32)
        return (normalised - penalty).astype(np.float32)


class TarGFReward(_NormalisedIncrement):
    """TarGF(SAC)'s reward: the normalised likelihood increment minus a collision penalty.

    Args:
        target: the target field, ``float32 (B, d) -> (B, d_a)`` at t = 0.01.
        layout: the task's state layout (where the agent part ``s_a`` lies).
        collision_penalty: reward subtracted per collision and step.
    """

    def __init__(
        self,
        target: Callable[[np.ndarray], np.ndarray],
        layout: StateLayout,
        collision_penalty: float = COLLISION_PENALTY,
    ) -> None:
        super().__init__(collision_penalty)
        self.target = target
        self.layout = layout

    def increment(self, batch: Transitions) -> np.ndarray:
        """``⟨s'_a − s_a, g_tar(s)⟩``."""
        score = self.target(np.ascontiguousarray(batch.states, dtype=np.float32))
        moved = self.layout.agent_part(batch.next_states) - self.layout.agent_part(batch.states)
        return np.einsum("ij,ij->i", moved, score)


class PseudoLikelihoodReward(_NormalisedIncrement):
    """Heuristic(SAC)'s reward: the normalised increment of a ball task's pseudo-likelihood
    (App. B.1) minus a collision penalty.

    Args:
        task: a Ball Rearrangement task.
        collision_penalty: reward subtracted per colliding ball pair and step.
    """

    def __init__(self, task: str, collision_penalty: float = COLLISION_PENALTY) -> None:
        super().__init__(collision_penalty)
        self.task = task

    def increment(self, batch: Transitions) -> np.ndarray:
        """``F(s') − F(s)``."""
        before = _core.balls.likelihoods(self.task, np.ascontiguousarray(batch.states))
        after = _core.balls.likelihoods(self.task, np.ascontiguousarray(batch.next_states))
        return np.asarray(after, dtype=np.float64) - np.asarray(before, dtype=np.float64)
