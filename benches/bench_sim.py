"""Simulation throughput through the Python API: support examples/s and env steps/s.

Run: ``python benches/bench_sim.py`` (after ``pip install .``). Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

import dualgf


def best_of(fn, repeats: int) -> float:
    """Smallest wall time of ``repeats`` calls of ``fn``, in seconds."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--steps", type=int, default=200, help="batched steps per timing")
    args = parser.parse_args()

    rows = []
    layouts, per_layout = 200, 1000
    t = best_of(
        lambda: dualgf.sample_support_examples(num_layouts=layouts, per_layout=per_layout),
        args.repeats,
    )
    rows.append(
        (
            "support examples (200 × 1000)",
            f"{layouts * per_layout / t:,.0f} examples/s",
            f"{t * 1e3:.1f} ms total",
        )
    )
    t = best_of(lambda: dualgf.sample_target_examples(count=100_000), args.repeats)
    rows.append(
        ("target examples (100,000)", f"{100_000 / t:,.0f} examples/s", f"{t * 1e3:.1f} ms total")
    )

    rng = np.random.default_rng(0)
    for b in (1, 64, 1024):
        env = dualgf.NavigationVectorEnv("tracking", b)
        env.reset(seed=0)
        actions = rng.uniform(-0.3, 0.3, size=(args.steps, b, 2)).astype(np.float32)

        def run(env: dualgf.NavigationVectorEnv = env, actions: np.ndarray = actions) -> None:
            for a in actions:
                env.step(a)

        t = best_of(run, args.repeats)
        rows.append(
            (
                f"env steps, B = {b}",
                f"{b * args.steps / t:,.0f} env-steps/s",
                f"{t / args.steps * 1e6:.1f} µs per batched step",
            )
        )

    print(f"dualgf {dualgf.__version__}, {platform.machine()}, {os.cpu_count()} cores")
    print()
    print("| benchmark | rate | time |")
    print("|---|---|---|")
    for name, rate, extra in rows:
        print(f"| {name} | {rate} | {extra} |")


if __name__ == "__main__":
    main()
