"""Exact target and support fields of Navigation scenes (App. D.8, Eq. 17–20).

What perfectly trained score networks would return: the score of the example densities
smoothed by the noise of level ``t`` (the planner's t = 0.01, App. C.1), computed in Rust
from the geometry each state encodes. The support density is uniform over the free space of
the agent centre; the target density is ``N(g, 0.1² I)`` truncated to it (App. A.1). The
free space is tabulated on square cells (the boundary cells super-sampled) and the Gaussian
integrated exactly over each, see ``crates/dualgf-sim/src/navigation/exact_score.rs``.

``plan(task, fields="exact")`` plans with them, so that a failure can be told apart as the
fields' or the planner's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from dualgf import _core
from dualgf._validation import as_float32, check_noise_level
from dualgf.errors import InvalidInputError

__all__ = ["DEFAULT_CELL_M", "ExactField", "exact_fields"]

#: Quadrature cell side in metres (ours: 1/22 of the noise's 11 mm standard deviation at
#: t = 0.01; halving it changes the scores by under 1 %, see ``tests/test_exact.py``).
DEFAULT_CELL_M = 0.0005


class ExactField:
    """The exact smoothed score of one Navigation density; ``float32 (B, 24) -> (B, 2)``.

    Args:
        kind: ``"target"`` or ``"support"``.
        t: noise level (default: the planner's, 0.01).
        cell: quadrature cell side, metres.
    """

    def __init__(self, kind: str, t: float | None = None, cell: float = DEFAULT_CELL_M) -> None:
        from dualgf.fields.sde import FIELD_T, marginal_std

        level = check_noise_level("t", t, allow_none=True)
        t = FIELD_T if level is None else level
        if kind not in ("target", "support"):
            raise InvalidInputError(f"kind must be 'target' or 'support', got {kind!r}")
        self.kind = kind
        self.t = t
        self.noise_std = float(marginal_std(t))
        self._score = _core.navigation.ExactScore(kind, self.noise_std, float(cell))
        self.metadata: dict[str, Any] = {
            "field": "exact",
            "kind": kind,
            "t": t,
            "noise_std": self.noise_std,
            "cell_m": float(cell),
        }

    def __call__(self, states: np.ndarray) -> np.ndarray:
        return self._score(as_float32(states, "states", (None, None)))

    def at_noise_level(self, t: float) -> ExactField:
        """The same density's exact score at noise level ``t``."""
        return ExactField(self.kind, t, self.metadata["cell_m"])

    def __repr__(self) -> str:
        return f"ExactField({self.kind!r}, t={self.t})"


def exact_fields(
    t: float | None = None, cell: float = DEFAULT_CELL_M
) -> tuple[ExactField, ExactField]:
    """The exact ``(target, support)`` fields of Navigation and Tracking at noise level ``t``."""
    return ExactField("target", t, cell), ExactField("support", t, cell)


def clearance(states: np.ndarray) -> np.ndarray:
    """``(B,)`` gap in metres between the agent disc and the nearest box or wall."""
    return _core.navigation.clearance(as_float32(states, "states", (None, None)))
