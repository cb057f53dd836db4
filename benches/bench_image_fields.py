"""Image-based DualGF (App. D.4) timings: pictures drawn per second, and the DualGF planner
step with the image fields against the state-based ones (native, and as Python callbacks),
at B = 1 and B = 100, the image encoded once per scene.

Run: ``python benches/bench_image_fields.py`` (after ``pip install .``). Prints Markdown.
Planners take turns episode by episode (``step_timing.interleaved``'s reasoning: a slower
stretch of the machine falls on all of them alike), and ratios are taken within one run.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

import dualgf
from dualgf.families.navigation.images import state_images
from dualgf.planning import plan
from dualgf.shipped import load_shipped_fields


def pictures_per_second(count: int, repeats: int) -> tuple[float, float]:
    """Pictures per second drawn by the core on one thread (its calls are serial): in
    batches of ``count`` states, and one at a time from Python (call overhead included)."""
    states = dualgf.sample_initial_states("navigation-dynamic", count, seed=0).states
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        state_images(states, goal=True)
        best = min(best, time.perf_counter() - start)
    one = states[:1]
    start = time.perf_counter()
    for _ in range(count):
        state_images(one, goal=True)
    single = time.perf_counter() - start
    return count / best, count / single


#: (row name, planner, fields, backend)
ROWS = (
    ("DualGF, state fields, native", "dualgf", "state", "native"),
    ("DualGF, state fields, Python callbacks", "dualgf", "state", "python"),
    ("DualGF(Image), image fields, native", "dualgf-image", "image", "native"),
    ("DualGF(Image), image fields, Python callbacks", "dualgf-image", "image", "python"),
)


def step_ms(batch: int, episodes: int, task: str) -> dict[str, tuple[float, float]]:
    """Mean and median planner ms per step (the whole batch) of each row, every step after
    the first (the first encodes the pictures and fills the cache), episodes interleaved."""
    fields = {s: load_shipped_fields(task, s) for s in ("state", "image")}
    times: dict[str, list[np.ndarray]] = {name: [] for name, *_ in ROWS}
    first: dict[str, list[float]] = {name: [] for name, *_ in ROWS}
    for seed in range(episodes):
        for name, planner, field_set, backend in ROWS:
            r = plan(
                task,
                planner=planner,
                fields=fields[field_set],
                num_episodes=batch,
                seed=seed * batch,
                field_backend=backend,
            )
            times[name].append(r.policy_seconds[1:])
            first[name].append(float(r.policy_seconds[0]))
    return {
        name: (
            float(np.concatenate(t).mean() * 1e3),
            float(np.median(np.concatenate(t)) * 1e3),
            float(np.mean(first[name]) * 1e3),
        )
        for name, t in times.items()
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=20, help="episodes per row and batch")
    parser.add_argument("--task", default="navigation-dynamic")
    args = parser.parse_args()
    torch.set_num_threads(1)
    batch_rate, single_rate = pictures_per_second(10_000, 5)
    print(f"pictures (64 × 64 × 3, goal drawn): {batch_rate:,.0f} /s in batches of 10 000, "
          f"{single_rate:,.0f} /s one call each (one thread)\n")  # fmt: skip
    for batch in (1, 100):
        rows = step_ms(
            batch, args.episodes if batch == 1 else max(2, args.episodes // 5), args.task
        )
        base, callbacks = rows[ROWS[0][0]][0], rows[ROWS[1][0]][0]
        print(f"### B = {batch} ({args.task}, planner ms per step for the whole batch)\n")
        print("| fields | mean | median | first step | × state native | × state callbacks |")
        print("|---|---|---|---|---|---|")
        for name, (mean, median, first) in rows.items():
            print(f"| {name} | {mean:.3f} | {median:.3f} | {first:.3f} | {mean / base:.1f} | "
                  f"{mean / callbacks:.1f} |")  # fmt: skip
        print()


if __name__ == "__main__":
    main()
