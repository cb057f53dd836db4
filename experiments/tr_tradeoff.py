"""DualGF's task return against PRM's, and how it depends on the safety of λ.

TR is the return over the *collision-free* episodes only (the paper's Table 4), so it rises
as SR falls: at a cautious λ many collision-free episodes are the ones that stalled in front
of a box and earned little. For each (λ_0, c′) this plans DualGF (the paper's rule) and
DualGF-settle on the same validation episodes (seeds from 1,000,000, disjoint from the
evaluation's) with the shipped fields, and prints SR, TRS, TR as a multiple of PRM's TR on
the same episodes, SR ∧ reached and the fraction of episodes that settle once they come
within 12.5 mm of the goal.

Run: ``python experiments/tr_tradeoff.py [--episodes 200] [--lambda0 16 8] [--c-prime 0 -2 -8]``.
"""

from __future__ import annotations

import argparse
import itertools

from common_args import VALIDATION_SEED

from dualgf.planners import DualGFParams
from dualgf.planning import plan

TASKS = ("navigation-static", "navigation-dynamic")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--lambda0", type=float, nargs="+", default=[16.0, 8.0])
    parser.add_argument("--c-prime", type=float, nargs="+", default=[0.0, -2.0, -8.0])
    parser.add_argument("--tasks", nargs="+", default=list(TASKS))
    args = parser.parse_args()
    print("| task | λ_0 | c′ | planner | SR | TRS | TR / PRM's TR | SR ∧ reached | settled |")
    print("|---|---|---|---|---|---|---|---|---|")
    for task in args.tasks:
        prm = plan(task, planner="prm", num_episodes=args.episodes, seed=VALIDATION_SEED)
        prm_tr = prm.summary()["tr"]
        print(f"| {task} | | | prm (2000) | 1.000 | | TR {prm_tr:.1f} | | |", flush=True)
        for lambda0, c_prime in itertools.product(args.lambda0, args.c_prime):
            for planner in ("dualgf", "dualgf-settle"):
                params = DualGFParams(
                    lambda0=lambda0, c_prime=c_prime, settle=planner == "dualgf-settle"
                )
                s = plan(
                    task, params=params, num_episodes=args.episodes, seed=VALIDATION_SEED
                ).summary()
                tr = "–" if s["tr"] is None else f"{s['tr']:.1f} ({s['tr'] / prm_tr:.2f}×)"
                settled = "–" if s["settled"] is None else f"{s['settled']:.2f}"
                print(
                    f"| {task} | {lambda0} | {c_prime} | {planner} | {s['sr']:.3f} "
                    f"| {s['trs']:.1f} | {tr} | {s['sr_reached']:.3f} | {settled} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
