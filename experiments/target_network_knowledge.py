"""What does the shipped Navigation target network know beyond its examples?

The shipped target field (`navigation-posterior-mlp`) reads the posterior mean of the
target examples given the goal, built with the target's own σ (0.1, App. A.1's
N(g, 0.1² I)): it knows the target's form, which examples alone do not give. This plans
DualGF and DualGF+ with it and with the paper's C.1 network (`navigation-mlp`, the plain
MLP over the state), trained on the same examples with the same budget, beside each other
on the evaluation's episodes (the seeds of `dualgf eval`, 100 episodes each), the shipped
support field and the planners' shipped settings in both (chosen for the shipped target
field on validation seeds), and prints mean ± std over the seeds.

The C.1 field is not shipped; make it with (20k steps, width 64, t_max 0.02, as shipped):

    dualgf sample target --count 100000 --seed 0 --out data/nav8-target.npz
    dualgf train --examples data/nav8-target.npz --out data/navigation-target-mlp64.safetensors \\
        --steps 20000 --hidden 64 --t-max 0.02 --seed 0 --threads 1 --network navigation-mlp

Run: ``python experiments/target_network_knowledge.py --c1 FIELD`` (the file made above).
"""

from __future__ import annotations

import argparse

import numpy as np
from common_args import NAVIGATION_TASKS

from dualgf.evaluation import DEFAULT_SEEDS
from dualgf.planning import plan
from dualgf.shipped import load_shipped_fields, shipped_field_path

TASKS = NAVIGATION_TASKS
PLANNERS = ("dualgf", "dualgf-plus")
METRICS = ("trs", "sr", "acn", "reached")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--c1", required=True, help="the C.1 target field file")
    parser.add_argument("--episodes", type=int, default=100)
    args = parser.parse_args()
    print("| task | planner | target network | " + " | ".join(METRICS) + " |")
    print("|---" * (3 + len(METRICS)) + "|")
    for task in TASKS:
        _, support = load_shipped_fields(task)
        targets = {
            "navigation-posterior-mlp (shipped)": shipped_field_path(task, "target"),
            "navigation-mlp (C.1)": args.c1,
        }
        for planner in PLANNERS:
            for name, target in targets.items():
                rows = [
                    plan(task, planner=planner, fields=(target, support),
                         num_episodes=args.episodes, seed=seed).summary()
                    for seed in DEFAULT_SEEDS
                ]  # fmt: skip
                cells = []
                for m in METRICS:
                    values = np.array([r[m] for r in rows], dtype=float)
                    cells.append(f"{values.mean():.2f} ± {values.std():.2f}")
                print(f"| {task} | {planner} | {name} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
