"""Choose DualGF's λ_0 and c′ per task on validation episodes.

The paper gives c′ = 8 and λ_0 ≥ 1 only for Clustering (App. D.1). This script runs a grid
of (λ_0, c′) on validation episodes, whose seeds (from 1,000,000 on) are disjoint from the
evaluation seeds (from 0), and prints SR and TRS for each task. For each task it names the
pair that maximises ``SR / max SR + TRS / max TRS`` over the grid: the paper's two primary
metrics (Table 1) weighted equally, so that neither a reckless agent (high TRS from the
episodes that happen to be free, low SR) nor a frozen one (high SR, no return) wins. Those
pairs are the defaults in ``dualgf/planners.py``.

Run: ``python experiments/tune_dualgf.py [--episodes 100] [--support F] [--seed 2000000]``
(``--target``, ``--support``: candidate field files in place of the shipped ones;
``--seed``: the first validation seed, for a confirmation on further episodes).
"""

from __future__ import annotations

import argparse
import itertools

from common_args import (
    NAVIGATION_TASKS,
    add_field_arguments,
    add_seed_argument,
    fields_from,
    validation_seed,
)

from dualgf.planners import DualGFParams
from dualgf.planning import plan

TASKS = NAVIGATION_TASKS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument(
        "--lambda0", type=float, nargs="+", default=[1.0, 2.0, 4.0, 8.0, 16.0, 32.0]
    )
    parser.add_argument("--c-prime", type=float, nargs="+", default=[-8.0, -2.0, 0.0, 2.0, 8.0])
    parser.add_argument("--tasks", nargs="+", default=list(TASKS))
    add_field_arguments(parser)
    add_seed_argument(parser)
    args = parser.parse_args()
    seed = validation_seed(parser, args)
    fields = fields_from(args)
    print("| λ_0 | c′ | " + " | ".join(f"{t} SR / TRS / SR∧reached" for t in args.tasks) + " |")
    print("|---|---|" + "---|" * len(args.tasks))
    scores: dict[str, list[tuple[float, float, float, float]]] = {t: [] for t in args.tasks}
    for lambda0, c_prime in itertools.product(args.lambda0, args.c_prime):
        params = DualGFParams(lambda0=lambda0, c_prime=c_prime)
        cells = []
        for task in args.tasks:
            s = plan(
                task,
                fields=fields,
                params=params,
                num_episodes=args.episodes,
                seed=seed,
            ).summary()
            cells.append(f"{s['sr']:.2f} / {s['trs']:.1f} / {s['sr_reached']:.2f}")
            scores[task].append((s["sr"], s["trs"], lambda0, c_prime))
        print(f"| {lambda0} | {c_prime} | " + " | ".join(cells) + " |")
    print()
    for task, rows in scores.items():
        top_sr = max(r[0] for r in rows) or 1.0
        top_trs = max(r[1] for r in rows) or 1.0
        sr, trs, lambda0, c_prime = max(rows, key=lambda r: r[0] / top_sr + r[1] / top_trs)
        print(f"{task}: λ_0 = {lambda0}, c′ = {c_prime} (SR {sr:.2f}, TRS {trs:.1f})")


if __name__ == "__main__":
    main()
