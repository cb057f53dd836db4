"""Planner timings: the DualGF step with the fields evaluated natively (the default) and as
Python callbacks of the PyTorch modules (``field_backend="python"``, on the threads ``plan``
gives them, ``dualgf/threads.py``), against the bare forwards; per-env-step cost when batched,
the physics, and PRM query times.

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
from dualgf.planning import plan
from dualgf.shipped import load_shipped_fields
from dualgf.threads import field_threads


def bare_forwards_ms(target, support, batch: int, repeats: int) -> float:
    """Median ms of the two eager PyTorch forwards on one (batch, d) tensor, nothing else."""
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


def native_forward_ms(native, batch: int, repeats: int) -> float:
    """Median ms of the native evaluator (both fields, Rust) on a (batch, d) array, called
    from Python (so it includes one call's conversion)."""
    x = dualgf.sample_initial_states("tracking", batch, seed=0).states
    times = []
    for _ in range(repeats + 5):
        start = time.perf_counter()
        native(x)
        times.append(time.perf_counter() - start)
    return float(np.median(times[5:]) * 1e3)


def dualgf_step_ms(
    fields,
    batch: int,
    *,
    task: str = "tracking",
    planner: str = "dualgf",
    backend: str = "python",
) -> tuple[float, float]:
    """Median ms per step of a DualGF (or DualGF+) rollout: (planner incl. the fields,
    whole step)."""
    result = plan(
        task, planner=planner, fields=fields, num_episodes=batch, seed=0, field_backend=backend
    )
    policy = result.policy_seconds[5:]
    total = policy + result.simulation_seconds[5:]
    return float(np.median(policy) * 1e3), float(np.median(total) * 1e3)


def mean_planner_ms(
    fields, planners: tuple[str, ...], *, episodes: int = 100, task: str = "tracking"
) -> list[tuple[float, float]]:
    """Mean ms per planner step over ``episodes`` single-episode rollouts (B = 1, native
    fields), every step counted (DualGF+'s lookahead makes some steps far longer than the
    median one), and the field rows evaluated per step, for each of ``planners``. The
    planners take turns episode by episode, so that a slower stretch of the machine falls
    on all of them alike: measured one after the other, DualGF's own mean moved 1.4×
    between runs, and the ratio with it."""
    times: dict[str, list[np.ndarray]] = {p: [] for p in planners}
    rows: dict[str, list[float]] = {p: [] for p in planners}
    for seed in range(episodes):
        for planner in planners:
            r = plan(
                task,
                planner=planner,
                fields=fields,
                num_episodes=1,
                seed=seed,
                field_backend="native",
            )
            times[planner].append(r.policy_seconds[1:])
            rows[planner].append(r.info.get("field_evaluations_per_step", 1.0))
    return [
        (float(np.concatenate(times[p]).mean() * 1e3), float(np.mean(rows[p]))) for p in planners
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--episodes", type=int, default=20, help="scenes for PRM timing")
    # 20 episodes were too few: DualGF+'s field rows per step on them moved from 4.65 to 6.00
    # with a settings change that moved the mean over 500 episodes by 2 %.
    parser.add_argument(
        "--mean-episodes", type=int, default=100, help="B = 1 episodes for the mean step"
    )
    args = parser.parse_args()
    fields = load_shipped_fields()
    target, support = fields
    for f in fields:
        f.warm_up(1)
        f.warm_up(1024)

    from dualgf.fields.native import native_fields

    native = native_fields(target, support)
    assert native is not None, "the shipped fields have a native evaluator"
    # Wrapped in lambdas, the two fields are called one after the other (two callbacks).
    separate = (lambda s: target(s), lambda s: support(s))
    rows = []

    def row(name: str, ms: float, note: str = "", unit: str = "ms") -> None:
        value = f"{ms:.3f} ms" if unit == "ms" else f"{ms * 1e3:.2f} µs"
        rows.append((name, value, note))

    # --- B = 1 -------------------------------------------------------------------
    bare1 = bare_forwards_ms(target, support, 1, args.repeats)
    row("two bare PyTorch forwards (eager, inference mode), B = 1", bare1)
    native1 = native_forward_ms(native, 1, args.repeats)
    row("native evaluator (both fields, Rust), B = 1", native1, f"1/{bare1 / native1:.1f} of bare")
    sep1, _ = dualgf_step_ms(separate, 1)
    row("DualGF planner step, two callbacks, B = 1", sep1, f"{sep1 / bare1:.2f} × bare")
    pol1, step1 = dualgf_step_ms(fields, 1)
    row("DualGF planner step, Python callbacks (the loaded fields), B = 1", pol1)
    npol1, nstep1 = dualgf_step_ms(fields, 1, backend="native")
    row("DualGF planner step, native fields, B = 1", npol1, f"1/{pol1 / npol1:.1f} of Python's")
    row("DualGF whole step (+ simulation), Python callbacks, B = 1", step1)
    row(
        "DualGF whole step (+ simulation), native, B = 1",
        nstep1,
        f"1/{step1 / nstep1:.1f} of Python's",
    )
    plus1, plus_step1 = dualgf_step_ms(fields, 1, planner="dualgf-plus", backend="native")
    row("DualGF+ planner step, native, B = 1", plus1, f"{plus1 / npol1:.2f} × DualGF's")
    row("DualGF+ whole step, native, B = 1", plus_step1, f"{plus_step1 / nstep1:.2f} × DualGF's")
    n = args.mean_episodes
    (mean_dualgf, _), (mean_plus, plus_rows) = mean_planner_ms(
        fields, ("dualgf", "dualgf-plus"), episodes=n
    )
    row(f"DualGF planner step, native, B = 1, mean of {n} episodes", mean_dualgf)
    row(
        f"DualGF+ planner step, native, B = 1, mean of {n} episodes",
        mean_plus,
        f"{mean_plus / mean_dualgf:.2f} × DualGF's; {plus_rows:.2f} field rows per step",
    )
    _, nav_step1 = dualgf_step_ms(fields, 1, task="navigation-dynamic", backend="native")
    row("DualGF whole step, native, Navigation (dynamic), B = 1", nav_step1)
    # Navigation (dynamic) is where DualGF+ imagines most (its circling escape is on there).
    dyn = "navigation-dynamic"
    (mean_dualgf_dyn, _), (mean_plus_dyn, plus_rows_dyn) = mean_planner_ms(
        fields, ("dualgf", "dualgf-plus"), task=dyn, episodes=n
    )
    row(f"DualGF planner step, native, Navigation (dynamic), B = 1, mean of {n}", mean_dualgf_dyn)
    row(
        f"DualGF+ planner step, native, Navigation (dynamic), B = 1, mean of {n}",
        mean_plus_dyn,
        f"{mean_plus_dyn / mean_dualgf_dyn:.2f} × DualGF's; "
        f"{plus_rows_dyn:.2f} field rows per step",
    )

    # --- B = 1024 ----------------------------------------------------------------
    bare1024 = bare_forwards_ms(target, support, 1024, 20)
    row("two bare PyTorch forwards, B = 1024", bare1024)
    native1024 = native_forward_ms(native, 1024, 20)
    row("native evaluator, B = 1024", native1024, f"1/{bare1024 / native1024:.1f} of PyTorch's")
    pol1024, step1024 = dualgf_step_ms(fields, 1024)
    row("DualGF planner step, Python, B = 1024", pol1024, f"{pol1024 / bare1024:.2f} × bare")
    npol1024, nstep1024 = dualgf_step_ms(fields, 1024, backend="native")
    row("DualGF planner step, native, B = 1024", npol1024, f"{npol1024 / native1024:.2f} × native")
    plus1024, _ = dualgf_step_ms(fields, 1024, planner="dualgf-plus", backend="native")
    row("DualGF+ planner step, native, B = 1024", plus1024, f"{plus1024 / npol1024:.2f} × DualGF's")
    row(
        "physics step, B = 1 / B = 1024 per env",
        0.0,
        f"{(nstep1 - npol1) * 1e3:.1f} / {(nstep1024 - npol1024) / 1024 * 1e3:.2f} µs",
    )
    row(
        "DualGF whole step, Python, B = 1024, per env-step",
        step1024 / 1024,
        f"{step1024 / bare1024:.2f} × the two PyTorch forwards alone",
        unit="us",
    )
    row(
        "DualGF whole step, native, B = 1024, per env-step",
        nstep1024 / 1024,
        f"{nstep1024 / native1024:.2f} × the native forward alone; "
        f"{nstep1024 / bare1024:.2f} × the two PyTorch forwards alone",
        unit="us",
    )

    # --- PRM -----------------------------------------------------------------------
    whole = {"navigation-dynamic": nav_step1, "tracking": nstep1}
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
                    f"{per_step:.3f} ms per step ({np.mean(p['plans']):.1f} plans per episode); "
                    f"{per_step / whole[task]:.1f} × DualGF's native whole step",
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
        if value == "0.000 ms":
            value, note = note, ""
        print(f"| {name} | {value} | {note} |")


if __name__ == "__main__":
    main()
