"""``torch.compile`` for a network of one's own, at B = 1: its compile time and per-call time
against the eager forward (inference mode), on the shipped Navigation target network, one
thread. Prints the number of calls after which compiling pays.

Run: ``python benches/bench_compile.py`` (minutes: most of it is the compile).
"""

from __future__ import annotations

import time

import numpy as np
import torch

import dualgf
from dualgf.shipped import load_shipped_fields


def per_call_us(forward, x: torch.Tensor, t: torch.Tensor, calls: int = 2000) -> float:
    with torch.inference_mode():
        for _ in range(50):
            forward(x, t)
        times = []
        for _ in range(calls):
            start = time.perf_counter()
            forward(x, t)
            times.append(time.perf_counter() - start)
    return float(np.median(times) * 1e6)


def main() -> None:
    torch.set_num_threads(1)
    target, _ = load_shipped_fields("navigation-static")
    module = target.module
    x = torch.from_numpy(dualgf.sample_initial_states("tracking", 1, seed=0).states)
    t = torch.full((1,), target.t)
    eager = per_call_us(module, x, t)
    start = time.perf_counter()
    compiled = torch.compile(module, dynamic=False)
    with torch.inference_mode():
        compiled(x, t)
    compile_s = time.perf_counter() - start
    fast = per_call_us(compiled, x, t)
    eager_again = per_call_us(module, x, t)
    saved = (min(eager, eager_again) - fast) * 1e-6
    print(
        f"torch {torch.__version__}: eager {eager:.1f} / {eager_again:.1f} µs, compiled "
        f"{fast:.1f} µs, compile {compile_s:.1f} s; pays after "
        f"{compile_s / saved:.0f} calls"
        if saved > 0
        else "compiling never pays here"
    )


if __name__ == "__main__":
    main()
