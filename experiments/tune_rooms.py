"""DualGF's settings for Room Rearrangement, chosen on validation rooms (App. D.1's λ_0 and
c′, and the controller's step norm).

The validation rooms are generated from another seed than the shipped set (``--rooms-seed``,
default 1): rooms of the same distribution that neither the fields' training nor the test
starts contain. Each is taken in its 8 views and shuffled as the test starts are
(``shuffle_rooms``, seed 1 000 000), and scored against its own 8 views: the coverage score
in both readings, ACN and SR (both readings of a collision), mean over episodes. Prints a
Markdown table, one row per setting.

Run: ``python experiments/tune_rooms.py [--rooms 83] [--lambda0 0.1 0.3 1 3]
[--c-prime 0 2 8] [--step-norm l2 inf] [--target FIELD]``.
"""

from __future__ import annotations

import argparse
import itertools
import time
from dataclasses import replace

from dualgf.families.rooms import coverage_scores
from dualgf.families.rooms.dataset import load_room_set, room_states, room_views, shuffle_rooms
from dualgf.planners import DualGFParams
from dualgf.planning import plan
from dualgf.shipped import load_shipped_fields
from dualgf.tasks import get_task

VALIDATION_SEED = 1_000_000
PLANNER = {"adaptive": "dualgf", "fixed": "dualgf-fixed", "zero": "dualgf-wo-sup"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rooms", type=int, default=83, help="validation rooms (× 8 views)")
    parser.add_argument("--rooms-seed", type=int, default=1)
    parser.add_argument("--lambda0", type=float, nargs="+", default=[0.1, 0.3, 1.0, 3.0])
    parser.add_argument("--c-prime", type=float, nargs="+", default=[0.0, 2.0, 8.0])
    parser.add_argument("--step-norm", nargs="+", default=["l2", "inf"])
    parser.add_argument("--rules", nargs="+", default=["adaptive", "fixed", "zero"])
    parser.add_argument("--target", help="a target field file in place of the shipped one")
    args = parser.parse_args()

    info = get_task("room")
    fields = list(load_shipped_fields("room"))
    if args.target:
        fields[0] = args.target
    rooms = load_room_set(seed=args.rooms_seed, count=args.rooms, test=0)
    views = room_views(rooms.scenes())
    references = room_states(views)
    starts = shuffle_rooms(views, seed=VALIDATION_SEED)
    episodes = len(starts["counts"])
    print(f"{args.rooms} validation rooms × 8 views = {episodes} episodes (seed {args.rooms_seed})")
    print(
        "| rule | step norm | λ_0 | c′ | CS (ref.) | CS (B.2) | CS start (ref.) | ACN | SR | "
        "SR (events) | s |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for rule, norm in itertools.product(args.rules, args.step_norm):
        grid = (
            [(0.0, 0.0)]
            if rule == "zero"
            else itertools.product(args.lambda0, args.c_prime if rule == "adaptive" else [0.0])
        )
        for lambda0, c_prime in grid:
            params = replace(
                DualGFParams(lambda0=lambda0, c_prime=c_prime), rule=rule, step_norm=norm
            )
            start = time.perf_counter()
            result = plan(
                starts,
                task="room",
                planner=PLANNER[rule],
                fields=fields,
                params=params,
                num_episodes=episodes,
                seed=VALIDATION_SEED,
            )
            seconds = time.perf_counter() - start
            s0, sf = result.states[0], result.states[-1]
            cs, cs_b2 = coverage_scores(info, s0, sf, views=references)
            cs_start, _ = coverage_scores(info, s0, s0, views=references)
            summary = result.summary()
            print(
                f"| {rule} | {norm} | {lambda0:g} | {c_prime:g} | {cs:.3f} | {cs_b2:.3f} | "
                f"{cs_start:.3f} | {summary['acn']:.3f} | {summary['sr']:.2f} | "
                f"{summary['sr_events']:.2f} | {seconds:.0f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
