"""Does a ball support field push touching balls apart?

Places ball 1 at a gap ``g`` to the right of ball 0 in 50 random 21-ball scenes (the other
19 balls where the initial-state sampler put them) and prints the median x-component of
the support score of both balls at t = 0.01. The exact score of a Gaussian-smoothed
hard-core density points away from the contact (ball 0 negative, ball 1 positive) with a
magnitude of several units at a gap of 0 and falls off over σ(0.01) ≈ 2.8 cm; a field that
has not learned the exclusion shows no dependence on the gap.

Run: ``python benches/probe_ball_support.py [FIELD.pt]`` (default: the shipped field).
"""

from __future__ import annotations

import sys

import numpy as np
import torch

import dualgf
from dualgf.fields import load_field
from dualgf.planning import load_shipped_fields

GAPS_M = (0.0, 0.005, 0.01, 0.02, 0.05, 0.1)


def main() -> None:
    torch.set_num_threads(1)
    support = load_field(sys.argv[1]) if len(sys.argv) > 1 else load_shipped_fields("clustering")[1]
    info = dualgf.get_task("clustering")
    scale, radius = info.position_scale, info.config["ball_radius"]
    states = dualgf.sample_initial_states("clustering", 50, seed=5).states
    print("| gap (m) | ball 0 x-score (median) | ball 1 x-score (median) | other balls |score| |")
    print("|---|---|---|---|")
    for gap in GAPS_M:
        s = states.copy()
        s[:, 3] = s[:, 0] + (2 * radius + gap) / scale
        s[:, 4] = s[:, 1]
        g = support(np.ascontiguousarray(s))
        print(
            f"| {gap} | {np.median(g[:, 0]):.2f} | {np.median(g[:, 2]):.2f} | "
            f"{np.median(np.abs(g[:, 4:])):.2f} |"
        )


if __name__ == "__main__":
    main()
