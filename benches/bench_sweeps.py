"""Sweep throughput: the same trials one after another in one process against a local Ray
cluster of ``--workers`` cores, and Ray's own overhead (start-up, scheduling a trivial task).

Run: ``python benches/bench_sweeps.py [--spec d3-target-noise] [--episodes 50] [--workers 2]``
(needs ``pip install '.[distributed]'``). Each mode writes into a fresh temporary folder, so
every trial runs; run it on an otherwise idle machine (the two modes share its cores).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from dualgf.sweeps.runner import run_sweep
from dualgf.sweeps.spec import load_spec


def ray_overhead(workers: int, tasks: int = 200) -> tuple[float, float]:
    """Seconds to start a local cluster, and ms per trivial task (submitted together,
    ``workers`` at a time), workers already started."""
    import ray

    start = time.perf_counter()
    ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
    started = time.perf_counter() - start

    @ray.remote(num_cpus=1)
    def nothing() -> None:
        return None

    ray.get([nothing.remote() for _ in range(workers)])  # the workers are up
    start = time.perf_counter()
    ray.get([nothing.remote() for _ in range(tasks)])
    per_task = (time.perf_counter() - start) / tasks * 1e3
    ray.shutdown()
    return started, per_task


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--spec", default="d3-target-noise")
    parser.add_argument("--episodes", type=int, default=None, help="episodes per trial")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    spec = load_spec(args.spec)
    if args.episodes is not None:
        spec = replace(spec, fixed={**spec.fixed, "episodes": args.episodes})
    trials = len(spec.trials())
    with tempfile.TemporaryDirectory() as folder:
        serial = run_sweep(spec, Path(folder) / "serial", serial=True, progress=False)
        on_ray = run_sweep(spec, Path(folder) / "ray", workers=args.workers, progress=False)
    started, per_task = ray_overhead(args.workers)
    rate = {
        name: trials / r.wall_seconds * 3600 for name, r in (("serial", serial), ("ray", on_ray))
    }
    print(
        f"{spec.name} ({spec.task}), {trials} trials, {spec.fixed.get('episodes')} episodes each\n"
    )
    print("| mode | wall s | trials per hour |")
    print("|---|---|---|")
    print(f"| one process, one after another | {serial.wall_seconds:.1f} | {rate['serial']:.0f} |")
    print(f"| Ray, {args.workers} workers | {on_ray.wall_seconds:.1f} | {rate['ray']:.0f} |")
    print(f"\nspeed-up {rate['ray'] / rate['serial']:.2f}×; Ray started in "
          f"{on_ray.ray_start_seconds:.1f} s within the sweep ({started:.1f} s alone); a trivial "
          f"task costs {per_task:.2f} ms once the workers are up")  # fmt: skip


if __name__ == "__main__":
    main()
