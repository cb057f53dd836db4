"""Where DualGF+'s clearance reading goes wrong: the estimate ``d̂ = s · r⁻¹(s ‖g_sup‖)``
(``crates/dualgf-core/src/dualgf_plus.rs``, the one-face model, read by the planner's own
code through ``dualgf._core.support_clearance``) against the true clearance,
for the exact support field (App. D.8) and the shipped one, on free states close to a box's
face, a box's corner or the arena wall.

Free states are drawn uniformly on new dynamic layouts (seed 777, disjoint from the
training examples' seed 1), and those within 6 mm of something are kept; each is labelled by
what is nearest: a wall, a box face, or a box corner (the nearest point of the box is a
vertex). Prints, per label, the median and 90th percentile of ``d̂ − d`` in units of ``s``.

Run: ``python experiments/clearance_reading.py [--layouts 50] [--per-layout 2000] [--support F]``
(``--support``: a support field file to read instead of the shipped one).
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from dualgf import _core
from dualgf.examples import sample_support_examples
from dualgf.families.navigation.exact import clearance, exact_fields
from dualgf.fields import load_field
from dualgf.shipped import load_shipped_fields
from dualgf.tasks import get_task

TASK = "navigation-dynamic"
NEAR_M = 0.006


def nearest_feature(agent: np.ndarray, boxes: np.ndarray, radius: float, wall_gap: float) -> str:
    """``"wall"``, ``"face"`` or ``"corner"``: what is nearest to the agent disc (``wall_gap``:
    its gap to the nearest wall)."""
    best, kind = math.inf, "face"
    for x, y, yaw, side in boxes:
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = agent[0] - x, agent[1] - y
        qx = max(abs(c * dx + s * dy) - side / 2, 0.0)
        qy = max(abs(-s * dx + c * dy) - side / 2, 0.0)
        distance = math.hypot(qx, qy)
        if distance < best:
            best, kind = distance, "corner" if qx > 0 and qy > 0 else "face"
    return "wall" if wall_gap < best - radius else kind


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--layouts", type=int, default=50)
    parser.add_argument("--per-layout", type=int, default=2000)
    parser.add_argument("--support", default=None, help="support field file (default: shipped)")
    args = parser.parse_args()
    info = get_task(TASK)
    examples = sample_support_examples(TASK, args.layouts, per_layout=args.per_layout, seed=777)
    states = examples.states.astype(np.float32)
    true_m = clearance(states)
    keep = true_m < NEAR_M
    states, true_m = states[keep], true_m[keep]
    decoded = _core.decode_states(TASK, states)
    radius = info.config["agent_radius"]
    inner = info.config["arena_half_extent"] - radius
    kinds = np.array(
        [
            nearest_feature(a, boxes, radius, inner - max(abs(a[0]), abs(a[1])))
            for a, boxes in zip(decoded["agents"], decoded["obstacles"], strict=True)
        ]
    )
    _, exact = exact_fields()
    learned = load_field(args.support) if args.support else load_shipped_fields(TASK)[1]
    s = exact.noise_std
    true = true_m / info.position_scale / s
    readings = {
        "exact": _core.support_clearance(exact(states), s) / s - true,
        "learned": _core.support_clearance(learned(states), s) / s - true,
    }
    print(f"{len(states)} free states within {NEAR_M * 1e3:.0f} mm, d̂ − d in units of s = σ(t):")
    print(
        "| nearest | states | true d (median) | exact: median / 90th pct "
        "| learned: median / 90th pct |"
    )
    print("|---|---|---|---|---|")
    for kind in ("face", "corner", "wall"):
        m = kinds == kind
        cells = [
            f"{np.median(r[m]):+.2f} / {np.percentile(r[m], 90):+.2f}" for r in readings.values()
        ]
        label = "wall" if kind == "wall" else f"box {kind}"
        print(f"| {label} | {m.sum()} | {np.median(true[m]):.2f} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
