"""The learned baselines' curves: copies each run's ``curve.csv`` to ``docs/learned/``, draws
them together (``docs/learned-curves.png``) and prints the last and best validation TRS.

Run after ``dualgf train-baseline`` for each method and task (default run directories):
``python benches/learned_curves.py``.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import numpy as np

from dualgf.learned.curves import plot_learning_curves, read_curve
from dualgf.planners import LEARNED_PLANNERS
from dualgf.tasks import tasks_of


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", default="runs/learned")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--docs", default="docs")
    args = parser.parse_args()
    docs = Path(args.docs)
    (docs / "learned").mkdir(parents=True, exist_ok=True)
    runs: dict[str, dict[str, Path]] = {}
    print("| method | task | steps | last TRS | best TRS (at steps) | last SR | env steps/s |")
    print("|---|---|---|---|---|---|---|")
    for task in tasks_of("navigation"):
        for method in LEARNED_PLANNERS:
            path = Path(args.runs) / f"{method}-{task}-s{args.seed}" / "curve.csv"
            if not path.exists():
                continue
            copy = docs / "learned" / f"{method}-{task}.csv"
            shutil.copyfile(path, copy)
            runs.setdefault(task, {})[method] = copy
            c = read_curve(copy)
            best = int(np.nanargmax(c["trs"]))
            print(
                f"| {method} | {task} | {int(c['steps'][-1])} | {c['trs'][-1]:.1f} | "
                f"{c['trs'][best]:.1f} ({int(c['steps'][best])}) | {c['sr'][-1]:.2f} | "
                f"{c['env_steps_per_second'][-1]:.0f} |"
            )
    if runs:
        print(f"wrote {plot_learning_curves(runs, docs / 'learned-curves.png')}")


if __name__ == "__main__":
    main()
