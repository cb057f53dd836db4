"""What the room table's means hide: coverage and collisions by the room's object count.

Plans the evaluation's 664 test starts of one seed (``dualgf eval``'s first, seed 0) with
each planner and prints, per object count (3–8), the number of test rooms, the coverage
score in both readings (per room, as ``coverage_scores``, then the mean over the rooms of
that count), ACN (object pairs touching per step) and SR in both readings of a collision.

Run: ``python experiments/room_breakdown.py [--planners dualgf dualgf-fixed dualgf-wo-sup]
[--seed 0]``.
"""

from __future__ import annotations

import argparse

import numpy as np

from dualgf import _core
from dualgf.families.rooms import coverage_scores
from dualgf.planning import plan
from dualgf.tasks import get_task

STARTS = 664  # the 83 test rooms × 8 views


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument(
        "--planners", nargs="+", default=["dualgf", "dualgf-fixed", "dualgf-wo-sup"]
    )
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    info = get_task("room")
    views = _core.rooms.test_views()
    print("| planner | objects | test rooms | CS (ref.) | CS (B.2) | ACN | SR | SR (events) |")
    print("|---|---|---|---|---|---|---|---|")
    for planner in args.planners:
        result = plan("room", planner=planner, num_episodes=STARTS, seed=args.seed)
        counts = result.scenes["counts"]
        per_episode = result.collisions.sum(axis=0)
        events = result.contact_events.sum(axis=0)
        for n in range(3, 9):
            rows = np.flatnonzero(counts == n)
            if rows.size == 0:
                continue
            cs, cs_b2 = coverage_scores(
                info, result.states[0][rows], result.states[-1][rows], views
            )
            acn = result.collisions[:, rows].mean()
            sr = (per_episode[rows] < n).mean()
            sr_events = (events[rows] < n).mean()
            print(
                f"| {planner} | {n} | {rows.size // 8} | {cs:.3f} | {cs_b2:.3f} | {acn:.3f} | "
                f"{sr:.2f} | {sr_events:.2f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
