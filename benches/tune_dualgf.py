"""Choose DualGF's λ_0 and c′ for a task family on validation episodes.

The paper gives c′ = 8 and λ_0 ≥ 1 only for Clustering (App. D.1). This script runs a grid
of (λ_0, c′) on validation episodes, whose seeds (from 1,000,000 on) are disjoint from the
evaluation seeds, and prints SR and TRS per task and their mean; the shipped default is
the pair with the best mean SR (TRS breaks ties).

Run: ``python benches/tune_dualgf.py [--episodes 100]``.
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np

from dualgf.planners import DualGFParams
from dualgf.planning import load_shipped_fields, plan

VALIDATION_SEED = 1_000_000
TASKS = ("navigation-static", "navigation-dynamic", "tracking")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--lambda0", type=float, nargs="+", default=[0.25, 0.5, 1.0, 2.0, 4.0])
    parser.add_argument("--c-prime", type=float, nargs="+", default=[-8.0, -2.0, 0.0, 2.0, 8.0])
    args = parser.parse_args()
    fields = load_shipped_fields()
    print("| λ_0 | c′ | " + " | ".join(f"{t} SR / TRS" for t in TASKS) + " | mean SR |")
    print("|---|---|" + "---|" * (len(TASKS) + 1))
    best = None
    for lambda0, c_prime in itertools.product(args.lambda0, args.c_prime):
        params = DualGFParams(lambda0=lambda0, c_prime=c_prime)
        cells, srs, trss = [], [], []
        for task in TASKS:
            s = plan(
                task, fields=fields, params=params, num_episodes=args.episodes, seed=VALIDATION_SEED
            ).summary()
            cells.append(f"{s['sr']:.2f} / {s['trs']:.1f}")
            srs.append(s["sr"])
            trss.append(s["trs"])
        score = (float(np.mean(srs)), float(np.mean(trss)))
        print(f"| {lambda0} | {c_prime} | " + " | ".join(cells) + f" | {score[0]:.3f} |")
        if best is None or score > best[0]:
            best = (score, lambda0, c_prime)
    print(
        f"\nbest: λ_0 = {best[1]}, c′ = {best[2]} (mean SR {best[0][0]:.3f}, mean TRS {best[0][1]:.1f})"
    )


if __name__ == "__main__":
    main()
