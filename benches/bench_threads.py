"""Torch threads against rayon: DualGF's step with the fields on 1 thread and on all cores.

For each batch size, ``plan("navigation-dynamic")`` with the shipped fields as TorchScript
is timed with ``DUALGF_FIELD_THREADS=1`` and ``=cores`` (best of ``--repeats``), in one run,
with the load average printed, since a busy core changes the answer most: a spinning OpenMP
worker then waits for it. The rule in ``dualgf/threads.py`` follows from these numbers. The
last columns time the native evaluator (``field_backend="native"``, no torch at all), the
default for these fields.

Run: ``python benches/bench_threads.py`` (start e.g. ``yes > /dev/null &`` to see a busy core).
"""

from __future__ import annotations

import argparse
import os
import time

import dualgf


def timed(
    batch: int, threads: int, steps: int, repeats: int, fields: object, backend: str
) -> tuple[float, float, float]:
    os.environ["DUALGF_FIELD_THREADS"] = str(threads)
    best = None
    for _ in range(repeats):
        start = time.perf_counter()
        r = dualgf.plan(
            "navigation-dynamic",
            fields=fields,
            num_episodes=batch,
            horizon=steps,
            field_backend=backend,
        )
        wall = time.perf_counter() - start
        row = (wall, r.policy_seconds.mean() * 1e3, r.simulation_seconds.mean() * 1e3)
        best = row if best is None or row[1] < best[1] else best
    assert best is not None
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 100, 1024, 4096])
    parser.add_argument("--steps", type=int, default=50)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    cores = os.cpu_count() or 1
    fields = dualgf.load_shipped_fields("navigation-dynamic")
    print(f"load average {os.getloadavg()[0]:.2f} on {cores} cores")
    print(
        "| B | TorchScript planner ms/step, 1 thread / all cores | physics ms/step (1 / all) "
        "| native planner ms/step | physics ms/step |"
    )
    print("|---|---|---|---|---|")
    for b in args.batches:
        one = timed(b, 1, args.steps, args.repeats, fields, "torchscript")
        all_ = timed(b, cores, args.steps, args.repeats, fields, "torchscript")
        native = timed(b, 1, args.steps, args.repeats, fields, "native")
        print(
            f"| {b} | {one[1]:.3f} / {all_[1]:.3f} | {one[2]:.3f} / {all_[2]:.3f} "
            f"| {native[1]:.3f} | {native[2]:.3f} |",
            flush=True,
        )
    os.environ.pop("DUALGF_FIELD_THREADS")


if __name__ == "__main__":
    main()
