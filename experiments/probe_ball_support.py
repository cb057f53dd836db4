"""Does a ball support field push touching balls apart?

In 50 random 21-ball scenes, puts ball 0 at the centre of the table and ball 1 at a gap
``g`` to its right, moves any other ball within 10 cm of the pair away, and prints the
median of ``score(ball 1).x − score(ball 0).x`` at t = 0.01: the part of the support score
that pushes the pair apart (positive) or together (negative); wall effects cancel in it.
The last column is that quantity for the exact smoothed density of an isolated pair of hard
discs (no walls, no other balls), by Monte Carlo: E[x₀ − x | x] / σ² over Gaussian draws of
the clean pair that do not overlap. It is several units at a gap of 0 and falls off over
σ(0.01) ≈ 2.8 cm; a field that has not learned the exclusion shows no dependence on the gap.

Run: ``python experiments/probe_ball_support.py [FIELD.safetensors]`` (default: the shipped field).
"""

from __future__ import annotations

import sys

import numpy as np
import torch

import dualgf
from dualgf.families.balls.exact import monte_carlo_pair_repulsion
from dualgf.fields import load_field
from dualgf.shipped import load_shipped_fields

GAPS_M = (0.0, 0.005, 0.01, 0.02, 0.05, 0.1)


def probe_states(gap: float, count: int = 50) -> np.ndarray:
    """``count`` 21-ball scenes with balls 0 and 1 side by side at the table's centre, a
    ``gap`` (metres) apart, and every other ball within 10 cm of the pair moved away."""
    info = dualgf.get_task("clustering")
    scale, radius = info.position_scale, info.config["ball_radius"]
    s = dualgf.sample_initial_states("clustering", count, seed=5).states.copy()
    half = (2 * radius + gap) / scale / 2
    s[:, 0:2] = (-half, 0.0)
    s[:, 3:5] = (half, 0.0)
    others = s[:, 6:].reshape(len(s), -1, 3)
    near = np.abs(others[:, :, 0]) < half + 0.1 / scale
    near &= np.abs(others[:, :, 1]) < 0.1 / scale
    others[near, 1] = np.where(others[near, 1] >= 0, 0.6, -0.6)
    s[:, 6:] = others.reshape(len(s), -1)
    return s


def main() -> None:
    torch.set_num_threads(1)
    support = load_field(sys.argv[1]) if len(sys.argv) > 1 else load_shipped_fields("clustering")[1]
    print(
        "| gap (m) | repulsion: score(1).x − score(0).x (median) | other balls' |score| "
        "| exact pair |"
    )
    print("|---|---|---|---|")
    for gap in GAPS_M:
        g = support(np.ascontiguousarray(probe_states(gap)))
        exact = monte_carlo_pair_repulsion(gap)
        print(
            f"| {gap} | {np.median(g[:, 2] - g[:, 0]):.2f} | {np.median(np.abs(g[:, 6:])):.2f} "
            f"| {exact:.2f} |"
        )


if __name__ == "__main__":
    main()
