"""Tracking under two readings of its reward, on the same episodes and trajectories.

The paper does not define Tracking's reward. Navigation's, the unnormalised target density
``exp(−‖x − g‖² / 2w²)`` (w = 0.1), was Tracking's too until it was found to pay for
hovering: the goal is re-drawn once the agent centre is within 15 mm of it, and the density
there is still 0.49 per step, so an agent that stays just outside the radius earns more than
one that reaches goals, each of which sends it at least 0.10 m away. Tracking's reward is
now Safety Gym's for goals re-drawn on reaching: ``(d_{t−1} − d_t) + 1[reached]`` in
normalised units, the bonus paid when the reached goal is re-drawn
(``crates/dualgf-sim/src/navigation/config.rs``).

For each planner this script plans ``--episodes`` Tracking episodes from ``--seed`` and
prints, from the same trajectories: SR, goals reached per episode, TRS and TR under the
reward the environment returns (checked against the formula above), TRS and TR under the
density reading (recomputed from the positions), and how much of the density reward was
earned 15–30 mm from the goal (hovering) with the share of steps spent there.

Run: ``python experiments/tracking_reward.py [--episodes 100] [--seed 0]`` (the evaluation's
first 100 episodes by default; nothing is chosen here).
"""

from __future__ import annotations

import argparse

import numpy as np

from dualgf import plan
from dualgf.families.navigation import goal_redraws
from dualgf.tasks import get_task

PLANNERS = ("dualgf", "dualgf-plus", "prm", "potential-field", "dualgf-wo-sup", "targf-sac")

#: Distances from the goal, in metres, that count as hovering: outside the reach radius
#: (15 mm) and within two of them.
HOVER = (0.015, 0.030)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--planners", nargs="+", default=list(PLANNERS))
    args = parser.parse_args()
    config = get_task("tracking").config
    scale, width = float(config["position_scale"]), float(config["reward_width"])
    weight, bonus = float(config["tracking_progress_weight"]), float(config["tracking_goal_bonus"])
    print(f"Tracking, {args.episodes} episodes from seed {args.seed}\n")
    print(
        "| planner | SR | goals / episode | TRS | TR | density TRS | density TR "
        "| steps 15–30 mm off | density reward earned there |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for planner in args.planners:
        result = plan("tracking", planner=planner, num_episodes=args.episodes, seed=args.seed)
        positions, goals = result.positions(), result.goals()
        held = goals[:-1]  # the goal during step t, before any re-draw
        before = np.linalg.norm(positions[:-1] - held, axis=-1)
        after = np.linalg.norm(positions[1:] - held, axis=-1)
        reached = goal_redraws(goals)
        progress = weight * (before - after) / scale + bonus * reached
        gap = float(np.abs(progress - result.rewards).max())
        if gap > 1e-4:
            raise SystemExit(f"{planner}: the environment's reward differs by {gap:.2e}")
        density = np.exp(-((after / scale) ** 2) / (2 * width**2))
        hovering = (after > HOVER[0]) & (after <= HOVER[1])
        success = result.success
        returns, density_returns = result.rewards.sum(axis=0), density.sum(axis=0)
        tr = returns[success].mean() if success.any() else float("nan")
        density_tr = density_returns[success].mean() if success.any() else float("nan")
        print(
            f"| {planner} | {success.mean():.2f} | {reached.sum(axis=0).mean():.2f} "
            f"| {np.mean(success * returns):.2f} | {tr:.2f} "
            f"| {np.mean(success * density_returns):.2f} | {density_tr:.2f} "
            f"| {hovering.mean():.2f} | {density[hovering].sum() / density.sum():.2f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
