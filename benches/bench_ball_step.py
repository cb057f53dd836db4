"""The Ball Rearrangement planner step: DualGF with the shipped fields, planner plus physics
per environment step, at B = 1 and B = 256, for each way the fields can be evaluated.

``field_backend="auto"`` evaluates the shipped ball networks natively in Rust; ``"python"``
calls the PyTorch modules back once per step (the path of any network the core does not
implement). The script uses only ``dualgf.plan``, so it also times an older install (where
``"auto"`` called TorchScript back) for a before/after ratio in one run.

Run: ``python benches/bench_ball_step.py [--backends auto python] [--task clustering]``.
"""

from __future__ import annotations

import argparse
import os
import platform

import numpy as np
import torch

import dualgf


def step_us(task: str, batch: int, backend: str, episodes_seed: int = 0) -> tuple[float, float]:
    """(planner, whole step) median µs per environment step of one batched DualGF rollout
    (the first 5 steps, warm-up, left out)."""
    result = dualgf.plan(
        task, planner="dualgf", num_episodes=batch, seed=episodes_seed, field_backend=backend
    )
    policy = np.asarray(result.policy_seconds[5:])
    total = policy + np.asarray(result.simulation_seconds[5:])
    return float(np.median(policy) / batch * 1e6), float(np.median(total) / batch * 1e6)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--task", default="clustering")
    parser.add_argument("--backends", nargs="+", default=["auto", "python"])
    parser.add_argument("--batches", nargs="+", type=int, default=[1, 256])
    parser.add_argument("--repeats", type=int, default=3, help="rollouts per cell (median)")
    args = parser.parse_args()
    print(
        f"dualgf at {os.path.dirname(dualgf.__file__)}, torch {torch.__version__}, "
        f"{platform.machine()}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}"
    )
    print("| task | backend | B | planner µs / env-step | whole step µs / env-step |")
    print("|---|---|---|---|---|")
    for batch in args.batches:
        for backend in args.backends:
            cells = [step_us(args.task, batch, backend, seed) for seed in range(args.repeats)]
            planner, whole = np.median(np.asarray(cells), axis=0)
            print(f"| {args.task} | {backend} | {batch} | {planner:.1f} | {whole:.1f} |")


if __name__ == "__main__":
    main()
