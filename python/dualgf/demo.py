"""``dualgf demo``: sample examples, roll out a naive straight-to-goal policy, draw the
examples and the trajectory (no fields needed; ``dualgf plan`` is the DualGF main job).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from dualgf._validation import check_seed
from dualgf.envs import NavigationEnv
from dualgf.examples import sample_support_examples, sample_target_examples
from dualgf.plotting import draw_scene, save_figure
from dualgf.tasks import get_task

__all__ = ["DemoResult", "run_demo"]


@dataclass
class DemoResult:
    """What the demo produced."""

    path: Path
    trajectory: np.ndarray
    collisions: np.ndarray
    total_reward: float


def straight_to_goal(agent: np.ndarray, goal: np.ndarray, v_max: float, dt: float) -> np.ndarray:
    """Head for the goal at full speed, without overshooting (a naive policy)."""
    delta = goal - agent
    dist = float(np.linalg.norm(delta))
    if dist == 0.0:
        return np.zeros(2, dtype=np.float32)
    return (delta / dist * min(v_max, dist / dt)).astype(np.float32)


def run_demo(
    path: str | os.PathLike[str] = "out/navigation.png",
    task: str = "navigation-dynamic",
    seed: int = 0,
) -> DemoResult:
    """Samples target and support examples, rolls out :func:`straight_to_goal` in one
    scene of ``task`` and writes a three-panel PNG to ``path``."""
    info = get_task(task)
    seed = check_seed(seed)
    scale = info.position_scale
    support = sample_support_examples(task, num_layouts=1, per_layout=1000, seed=seed)
    target = sample_target_examples(task, count=2000, seed=seed)

    env = NavigationEnv(task)
    env.reset(seed=seed)
    scene = env.scene()
    trajectory, collisions, total = [scene["agent"].copy()], [], 0.0
    for _ in range(info.horizon):
        s = env.scene()
        action = straight_to_goal(s["agent"], s["goal"], info.v_max, info.dt)
        _, reward, terminated, truncated, step_info = env.step(action)
        trajectory.append(env.scene()["agent"].copy())
        collisions.append(step_info["collisions"])
        total += reward
        if terminated or truncated:
            break
    traj = np.array(trajectory)
    hits = np.array(collisions)

    fig, axes = plt.subplots(1, 3, figsize=(15, 5))
    from dualgf import _core

    layout = _core.decode_states(task, support.states[:1])
    support_scene = {
        "agent": layout["agents"][0],
        "goal": layout["goals"][0],
        "obstacles": layout["obstacles"][0],
    }
    draw_scene(axes[0], support_scene, info, show_agent=False, show_goal=False)
    axes[0].scatter(*(support.states[:, :2] * scale).T, s=3, c="tab:green", alpha=0.6)
    axes[0].set_title(f"Support examples\n{len(support)} agents in one layout")

    offsets = (target.states[:, :2] - target.states[:, 2:4]) * scale
    axes[1].scatter(*offsets.T, s=2, alpha=0.4, c="tab:orange")
    axes[1].plot(0, 0, marker="*", ms=14, color="#d62728", mec="k")
    lim = 4 * info.config["target_std"] * scale
    axes[1].set_xlim(-lim, lim)
    axes[1].set_ylim(-lim, lim)
    axes[1].set_aspect("equal")
    axes[1].set_title(f"Target examples\nagent − goal (m), {len(target)} layouts")

    draw_scene(axes[2], {**scene, "agent": traj[-1]}, info)
    axes[2].plot(*traj.T, "-", color="tab:blue", lw=1.5)
    hit_points = traj[1:][hits > 0]
    if len(hit_points):
        axes[2].scatter(*hit_points.T, s=12, c="red", zorder=6, label="collision")
        axes[2].legend(loc="lower right")
    axes[2].set_title(
        f"{task}: straight-to-goal policy\nreturn {total:.1f}, "
        f"{int((hits > 0).sum())} colliding steps"
    )
    out = save_figure(fig, path)
    return DemoResult(path=out, trajectory=traj, collisions=hits, total_reward=total)
