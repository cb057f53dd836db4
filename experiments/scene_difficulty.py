"""How hard the Navigation and Tracking scenes are: what a straight-to-goal agent achieves.

For each task, over ``--scenes`` seeded initial scenes (seeds 0, 1, ...):
- *straight segment free*: the disc swept along the straight segment from the start to
  the (first) goal touches nothing (exact capsule test in Rust);
- *straight agent SR*: success rate of DualGF wo Sup driven by the exact target score of
  ``N(g, 0.1² I)`` (``dualgf.analytic.navigation_goal_score``): an agent that heads
  straight for the goal; in Tracking it must also survive every later goal;
- *wo Sup SR*: the ``dualgf-wo-sup`` planner with the shipped target field;
- *PRM solves*: the fraction of episodes in which PRM with 2000 samples found a path at
  every (re-)plan. Every scene is solvable by construction: its goal is drawn only where a
  conservative grid over the free space connects it to the start
  (``crates/dualgf-sim/src/navigation/connectivity.rs``).

The paper's wo Sup, nearly a straight-to-goal agent, succeeds in 7 % / 9 % / 11 % of its
Navigation (static) / Navigation (dynamic) / Tracking episodes (Table 1).

Run: ``python experiments/scene_difficulty.py [--scenes 1000]``.
"""

from __future__ import annotations

import argparse

import numpy as np
from common_args import NAVIGATION_TASKS

from dualgf import _core, plan
from dualgf.analytic import navigation_goal_score, zero_score
from dualgf.planners import PRMParams

TASKS = NAVIGATION_TASKS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenes", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    n, seed = args.scenes, args.seed
    print(f"{n} scenes per task from seed {seed}")
    print("| task | straight segment free | straight agent SR | wo Sup SR | PRM (2000) solves |")
    print("|---|---|---|---|---|")
    for task in TASKS:
        free = _core.navigation.straight_line_free(task, n, seed).mean()
        straight = plan(
            task,
            planner="dualgf-wo-sup",
            fields=(navigation_goal_score, zero_score),
            num_episodes=n,
            seed=seed,
        ).summary()["sr"]
        wo_sup = plan(task, planner="dualgf-wo-sup", num_episodes=n, seed=seed).summary()["sr"]
        prm = plan(
            task, planner="prm", params=PRMParams(num_samples=2000), num_episodes=n, seed=seed
        )
        failures = np.asarray(prm.info["planning"]["failures"])
        solved = float((failures == 0).mean())
        print(f"| {task} | {free:.3f} | {straight:.3f} | {wo_sup:.3f} | {solved:.3f} |")


if __name__ == "__main__":
    main()
