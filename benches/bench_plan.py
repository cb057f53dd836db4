"""Planner timings: the DualGF step through the Rust callback path against its two bare
TorchScript forwards (the fields on the threads ``plan`` gives them, ``dualgf/threads.py``),
the fused call, per-env-step cost when batched, the physics, and PRM query times.

Run: ``python benches/bench_plan.py`` (after ``pip install .``). Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
import torch

import dualgf
from dualgf.planners import PRMParams
from dualgf.planning import load_shipped_fields, plan
from dualgf.threads import field_threads


def bare_forwards_ms(target, support, batch: int, repeats: int) -> float:
    """Median ms of the two TorchScript forwards on one (batch, d) tensor, nothing else."""
    x = torch.from_numpy(dualgf.sample_initial_states("tracking", batch, seed=0).states)
    t = torch.full((batch,), target.t)
    times = []
    with torch.inference_mode(), field_threads(batch):
        for _ in range(repeats + 5):
            start = time.perf_counter()
            target.module(x, t)
            support.module(x, t)
            times.append(time.perf_counter() - start)
    return float(np.median(times[5:]) * 1e3)


def fused_forward_ms(fused, batch: int, repeats: int) -> float:
    """Median ms of the one fused TorchScript call (both fields) on a (batch, d) array."""
    x = dualgf.sample_initial_states("tracking", batch, seed=0).states
    fused.warm_up(batch)
    times = []
    with field_threads(batch):
        for _ in range(repeats + 5):
            start = time.perf_counter()
            fused(x)
            times.append(time.perf_counter() - start)
    return float(np.median(times[5:]) * 1e3)


def dualgf_step_ms(
    fields, batch: int, episodes_seed: int, planner: str = "dualgf"
) -> tuple[float, float]:
    """Median ms per step of a DualGF (or DualGF+) rollout: (planner incl. callbacks, whole
    step)."""
    result = plan(
        "tracking", planner=planner, fields=fields, num_episodes=batch, seed=episodes_seed
    )
    policy = result.policy_seconds[5:]
    total = policy + result.simulation_seconds[5:]
    return float(np.median(policy) * 1e3), float(np.median(total) * 1e3)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--episodes", type=int, default=20, help="scenes for PRM timing")
    args = parser.parse_args()
    fields = load_shipped_fields()
    target, support = fields
    for f in fields:
        f.warm_up(1)
        f.warm_up(1024)

    from dualgf.fields.fused import FusedFields

    fused = FusedFields(target, support)
    # Wrapped in lambdas, the two fields are called one after the other (two callbacks).
    separate = (lambda s: target(s), lambda s: support(s))
    rows = []
    bare1 = bare_forwards_ms(target, support, 1, args.repeats)
    pol1, step1 = dualgf_step_ms(fields, 1, 0)
    rows.append(("two bare TorchScript forwards, B = 1", f"{bare1:.3f} ms", ""))
    fused1 = fused_forward_ms(fused, 1, args.repeats)
    rows.append(
        ("one fused call (both fields), B = 1", f"{fused1:.3f} ms", f"{fused1 / bare1:.2f} × bare")
    )
    sep1, _ = dualgf_step_ms(separate, 1, 0)
    rows.append(
        (
            "DualGF planner step, two callbacks, B = 1",
            f"{sep1:.3f} ms",
            f"{sep1 / bare1:.2f} × bare",
        )
    )
    rows.append(
        (
            "DualGF planner step (one fused callback + λ), B = 1",
            f"{pol1:.3f} ms",
            f"{pol1 / bare1:.2f} × bare",
        )
    )
    rows.append(
        (
            "DualGF whole step (+ simulation), B = 1",
            f"{step1:.3f} ms",
            f"{step1 / bare1:.2f} × bare",
        )
    )
    plus1, plus_step1 = dualgf_step_ms(fields, 1, 0, planner="dualgf-plus")
    rows.append(
        (
            "DualGF+ planner step (one fused callback, both fields once), B = 1",
            f"{plus1:.3f} ms",
            f"{plus1 / pol1:.2f} × DualGF's planner step",
        )
    )
    rows.append(
        (
            "DualGF+ whole step (+ simulation), B = 1",
            f"{plus_step1:.3f} ms",
            f"{plus_step1 / step1:.2f} × DualGF's whole step",
        )
    )
    bare1024 = bare_forwards_ms(target, support, 1024, 20)
    pol1024, step1024 = dualgf_step_ms(fields, 1024, 0)
    rows.append(("two bare TorchScript forwards, B = 1024", f"{bare1024:.3f} ms", ""))
    fused1024 = fused_forward_ms(fused, 1024, 20)
    rows.append(
        ("one fused call, B = 1024", f"{fused1024:.3f} ms", f"{fused1024 / bare1024:.2f} × bare")
    )
    rows.append(
        ("DualGF planner step, B = 1024", f"{pol1024:.3f} ms", f"{pol1024 / bare1024:.2f} × bare")
    )
    plus1024, _ = dualgf_step_ms(fields, 1024, 0, planner="dualgf-plus")
    rows.append(
        (
            "DualGF+ planner step, B = 1024",
            f"{plus1024:.3f} ms",
            f"{plus1024 / pol1024:.2f} × DualGF's planner step",
        )
    )
    rows.append(
        (
            "physics step, B = 1 / B = 1024 per env",
            f"{(step1 - pol1) * 1e3:.1f} / {(step1024 - pol1024) / 1024 * 1e3:.2f} µs",
            "",
        )
    )
    rows.append(
        (
            "DualGF whole step, B = 1024, per env-step",
            f"{step1024 / 1024 * 1e3:.2f} µs",
            f"1/{step1 / (step1024 / 1024):.0f} of B = 1; "
            f"{step1024 / fused1024:.2f} × the fused forward alone",
        )
    )
    for n in (500, 2000):
        for task in ("navigation-dynamic", "tracking"):
            r = plan(
                task,
                planner="prm",
                params=PRMParams(num_samples=n),
                num_episodes=args.episodes,
                seed=0,
            )
            p = r.info["planning"]
            per_query = np.sum(p["planning_seconds"]) / np.sum(p["plans"]) * 1e3
            per_step = np.sum(p["planning_seconds"]) / (r.num_episodes * r.horizon) * 1e3
            rows.append(
                (
                    f"PRM {n} samples, {task}",
                    f"{per_query:.2f} ms per query",
                    f"{per_step:.3f} ms per step ({np.mean(p['plans']):.1f} plans per episode)",
                )
            )
    print(
        f"load average {os.getloadavg()[0]:.2f}; torch threads during plan: 1 (dualgf/threads.py)"
    )
    print(
        f"dualgf {dualgf.__version__}, {platform.machine()}, {os.cpu_count()} cores, "
        f"torch {torch.__version__}, {torch.get_num_threads()} threads"
    )
    print()
    print("| measurement | time | note |")
    print("|---|---|---|")
    for name, value, note in rows:
        print(f"| {name} | {value} | {note} |")


if __name__ == "__main__":
    main()
