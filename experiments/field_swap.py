"""Which learned field makes DualGF differ from DualGF with the exact fields?

DualGF plans each Navigation task four times on the same validation episodes (seeds from
1,000,000, disjoint from the evaluation's) with the same settings, its fields taken from
the shipped pair and the exact pair of App. D.8 in every combination, and prints SR, TRS,
SR ∧ reached and ACN. A column that moves with one field and not the other names the field
that makes the difference. It then prints the learned target field's magnitude against the
exact one's by the agent's distance to its goal, on the states those episodes visit (every
tenth step of the learned pair's episodes), where the two differ most.

Run: ``python experiments/field_swap.py [--episodes 200] [--support F] [--target F]``.
"""

from __future__ import annotations

import argparse

import numpy as np
from common_args import NAVIGATION_TASKS, VALIDATION_SEED, add_field_arguments, fields_from

from dualgf.families.navigation.exact import exact_fields
from dualgf.planning import plan

TASKS = NAVIGATION_TASKS
#: Bands of the agent's distance to its goal, in the state's position units.
DISTANCE_BANDS = ((0.0, 0.05), (0.05, 0.1), (0.1, 0.2), (0.2, 0.4), (0.4, 0.8), (0.8, 3.0))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--tasks", nargs="+", default=list(TASKS))
    add_field_arguments(parser)
    args = parser.parse_args()
    learned_target, learned_support = fields_from(args)
    exact_target, exact_support = exact_fields()
    pairs = {
        "learned / learned": (learned_target, learned_support),
        "exact / exact": (exact_target, exact_support),
        "learned / exact": (learned_target, exact_support),
        "exact / learned": (exact_target, learned_support),
    }
    print("| task | target / support | SR | TRS | SR ∧ reached | ACN |")
    print("|---|---|---|---|---|---|")
    visited = []
    for task in args.tasks:
        for name, fields in pairs.items():
            result = plan(task, fields=fields, num_episodes=args.episodes, seed=VALIDATION_SEED)
            s = result.summary()
            print(
                f"| {task} | {name} | {s['sr']:.3f} | {s['trs']:.1f} | {s['sr_reached']:.3f} "
                f"| {s['acn']:.4f} |",
                flush=True,
            )
            if name == "learned / learned":
                visited.append(result.states[::10].reshape(-1, result.states.shape[-1]))
    states = np.ascontiguousarray(np.concatenate(visited), dtype=np.float32)
    learned, exact = learned_target(states), exact_target(states)
    learned_norm, exact_norm = np.linalg.norm(learned, axis=1), np.linalg.norm(exact, axis=1)
    cosine = (learned * exact).sum(axis=1) / np.maximum(learned_norm * exact_norm, 1e-12)
    distance = np.linalg.norm(states[:, :2] - states[:, 2:4], axis=1)
    print()
    print("| distance to goal | states | ‖learned‖ / ‖exact‖ (median) | cosine (mean) | ‖exact‖ |")
    print("|---|---|---|---|---|")
    for low, high in DISTANCE_BANDS:
        band = (distance >= low) & (distance < high)
        if band.any():
            ratio = np.median(learned_norm[band] / np.maximum(exact_norm[band], 1e-12))
            print(
                f"| {low}–{high} | {band.sum()} | {ratio:.3f} | {cosine[band].mean():.3f} "
                f"| {np.median(exact_norm[band]):.1f} |"
            )


if __name__ == "__main__":
    main()
