"""The support field against the exact one at the noise levels DualGF+ can read it at.

For each noise level t, the median cosine and magnitude ratio (learned / exact) of the
support score on the held-out states of ``dualgf field-quality``, binned by the agent's
clearance in units of the level's smoothing ``s = σ(t) · 0.11 m``: whether a field is as
accurate at a lower ``support_t`` (``DualGFPlusParams``) as at its own level.

Run: ``python experiments/support_levels.py [--support F] [--t 0.01 0.006 0.004]``.
"""

from __future__ import annotations

import argparse

import numpy as np

from dualgf.families.navigation.exact import ExactField, clearance
from dualgf.field_quality import held_out_states
from dualgf.fields import load_field
from dualgf.fields.sde import marginal_std
from dualgf.shipped import load_shipped_fields
from dualgf.tasks import get_task

#: Clearance bins, in units of s.
BINS = ((0.0, 0.5), (0.5, 1.0), (1.0, 1.5), (1.5, 2.0), (2.0, 3.0))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--support", default=None, help="support field file (default: shipped)")
    parser.add_argument("--t", type=float, nargs="+", default=[0.01, 0.006, 0.004])
    args = parser.parse_args()
    _, support = load_shipped_fields("navigation-dynamic")
    if args.support is not None:
        support = load_field(args.support, kind="support")
    scale = get_task("navigation-dynamic").position_scale
    states = held_out_states()
    clear = clearance(states)
    print("| t | s (mm) | " + " | ".join(f"{lo}–{hi} s: cos / ratio" for lo, hi in BINS) + " |")
    print("|---|---|" + "---|" * len(BINS))
    for t in args.t:
        s = float(marginal_std(t)) * scale
        learned = support.at_noise_level(t)(states)
        exact = ExactField("support", t)(states)
        norms = np.linalg.norm(learned, axis=1), np.linalg.norm(exact, axis=1)
        cosine = (learned * exact).sum(axis=1) / np.maximum(norms[0] * norms[1], 1e-12)
        ratio = norms[0] / np.maximum(norms[1], 1e-12)
        cells = []
        for lo, hi in BINS:
            inside = (clear >= lo * s) & (clear < hi * s)
            cells.append(f"{np.median(cosine[inside]):.3f} / {np.median(ratio[inside]):.2f}")
        print(f"| {t} | {s * 1000:.1f} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
