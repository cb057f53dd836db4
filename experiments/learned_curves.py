"""The learned baselines' curves: copies each run's ``curve.csv`` to ``docs/learned/``, draws
them together per family (``docs/learned-curves.png`` for Navigation/Tracking,
``docs/learned-curves-balls.png`` for Ball Rearrangement) and prints the last and best
validation value of each family's first curve metric (TRS; final log PL).

Run after ``dualgf train-baseline`` for each method and task (default run directories):
``python experiments/learned_curves.py``. A method and task with no run directory keep the curve
already in ``docs/learned/`` (so one retrained baseline redraws the picture with the rest).
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import numpy as np

from dualgf.families import FAMILIES
from dualgf.learned.curves import plot_learning_curves, read_curve
from dualgf.planners import LEARNED_PLANNERS

#: Picture of each family's curves, in ``--docs``.
PICTURES = {"navigation": "learned-curves.png", "balls": "learned-curves-balls.png"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", default="runs/learned")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--docs", default="docs")
    args = parser.parse_args()
    docs = Path(args.docs)
    (docs / "learned").mkdir(parents=True, exist_ok=True)
    for family in FAMILIES.values():
        key, title = family.curve_metrics[0]
        other, other_title = family.curve_metrics[1]
        runs: dict[str, dict[str, Path]] = {}
        print(
            f"\n| method | task | steps | last {title} | best {title} (at steps) | "
            f"last {other_title} | env steps/s |"
        )
        print("|---|---|---|---|---|---|---|")
        for task in family.tasks:
            for method in LEARNED_PLANNERS:
                path = Path(args.runs) / f"{method}-{task}-s{args.seed}" / "curve.csv"
                copy = docs / "learned" / f"{method}-{task}.csv"
                if method not in family.planners:
                    continue
                if path.exists():
                    shutil.copyfile(path, copy)
                elif not copy.exists():
                    continue
                runs.setdefault(task, {})[method] = copy
                c = read_curve(copy)
                best = int(np.nanargmax(c[key]))
                k, o = family.metric_digits.get(key, 3), family.metric_digits.get(other, 3)
                print(
                    f"| {method} | {task} | {int(c['steps'][-1])} | {c[key][-1]:.{k}f} | "
                    f"{c[key][best]:.{k}f} ({int(c['steps'][best])}) | {c[other][-1]:.{o}f} | "
                    f"{c['env_steps_per_second'][-1]:.0f} |"
                )
        if runs:
            picture = docs / PICTURES[family.name]
            print(f"wrote {plot_learning_curves(runs, picture, family.curve_metrics)}")


if __name__ == "__main__":
    main()
