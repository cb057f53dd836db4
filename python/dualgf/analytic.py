"""Fields with known answers, as plain numpy callables (no training): for tests,
benchmarks and for telling a field error from a planner error.

Each maps float32 states ``(B, d)`` to float32 gradients of the agent part ``(B, d_a)``,
the contract of ``dualgf.plan(..., fields=(target, support))``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["clustering_mode_score", "navigation_goal_score", "repulsion_score", "zero_score"]


def navigation_goal_score(states: np.ndarray) -> np.ndarray:
    """Navigation: the exact score of the target density ``N(g, 0.1² I)`` (normalised)."""
    return np.ascontiguousarray((states[:, 2:4] - states[:, :2]) / 0.01, dtype=np.float32)


def zero_score(states: np.ndarray, agent_dim: int = 2) -> np.ndarray:
    """A field that is zero everywhere (``agent_dim`` outputs)."""
    return np.zeros((states.shape[0], agent_dim), dtype=np.float32)


def _clustering_centres() -> np.ndarray:
    """Clustering's first mode of Eq. 15 in normalised units: class ``k`` at angle
    ``k · 120°`` on the 0.18 m circle (positions / 0.275 m)."""
    angles = np.arange(3) * 2 * np.pi / 3
    return np.stack([np.cos(angles), np.sin(angles)], axis=1) * 0.18 / 0.275


def clustering_mode_score(states: np.ndarray) -> np.ndarray:
    """Ball Rearrangement: the exact score of one Clustering mode, every ball drawn to its
    class centre, ``(c_k − x) / σ²`` with σ = 0.05 m (states ``[x, y, class]`` per ball)."""
    balls = states.reshape(states.shape[0], -1, 3)
    centres = _clustering_centres()[balls[:, :, 2].round().astype(int)]
    sigma = 0.05 / 0.275
    grad = (centres - balls[:, :, :2]) / sigma**2
    return np.ascontiguousarray(grad.reshape(states.shape[0], -1), dtype=np.float32)


def repulsion_score(states: np.ndarray) -> np.ndarray:
    """Ball Rearrangement: a support-like field pushing each ball away from the balls
    closer than 2.5 radii (``Σ_j (x_i − x_j) / ‖x_i − x_j‖²``)."""
    balls = states.reshape(states.shape[0], -1, 3)[:, :, :2]
    diff = balls[:, :, None, :] - balls[:, None, :, :]
    dist = np.linalg.norm(diff, axis=-1) + np.eye(balls.shape[1])
    near = (dist < 2.5 * 0.025 / 0.275) & (dist > 0)
    push = (diff / dist[..., None] ** 2 * near[..., None]).sum(axis=2)
    return np.ascontiguousarray(push.reshape(states.shape[0], -1), dtype=np.float32)
