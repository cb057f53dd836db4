"""The smoothed support score of hard balls in a box, exact for isolated pairs.

What a perfectly trained ball support network would return, in the dilute limit: the
support density is uniform over the collision-free scenes (§3), so for ``N`` hard discs of
radius ``r`` whose centres lie in the box ``[-L, L]²`` its log-density is, to second order
in the density (the second virial approximation),

    log p(x) ≈ Σ_i w(x_i) + Σ_{i<j} φ(‖x_i − x_j‖) + const,

with every term smoothed exactly by the noise of level t (each coordinate ``+ σ(t) z``):

- the wall term of one centre, uniform on the box:
  ``w(x) = Σ_k log[Φ((L − x_k)/σ) − Φ((−L − x_k)/σ)]``;
- the pair term, the exclusion of two discs: the difference ``u = x_i − x_j`` carries noise
  of standard deviation ``s = √2 σ``, so ``φ(ρ) = log P(‖ρ e + s n‖ ≥ 2r)`` with ``n``
  standard normal in the plane, i.e. ``log Q₁(ρ/s, 2r/s)`` (Marcum's Q function), which is
  tabulated here by quadrature of the Rice density.

The score ``∂/∂x_i`` is ``w′(x_i) + Σ_j φ′(ρ_ij) (x_i − x_j)/ρ_ij``. It is exact for two balls
far from the walls (:func:`monte_carlo_pair_repulsion` measures that case)
and leaves out three-ball correlations, which are small at the tasks' packing fraction
(0.16). It needs no training and reads any ball count, so ``plan(task,
fields=(target, PairSupportField()))`` tells a support field's learning error apart from
what the planner's rule does with a correct one.
"""

from __future__ import annotations

import math
from functools import cache
from typing import Any

import numpy as np
import torch

from dualgf._validation import as_float32
from dualgf.errors import InvalidInputError

__all__ = ["PairSupportField", "monte_carlo_pair_repulsion"]

#: Grid step of the tabulated pair term, in normalised units (1/200 of the noise's
#: standard deviation at t = 0.01; a 5× finer grid with twice the quadrature points
#: gives the same pair repulsion to 3 decimals).
_RHO_STEP = 5e-4
#: Quadrature points over the disc of radius 2r in the Rice integral.
_QUADRATURE_POINTS = 2000
#: φ′ is tabulated up to 2r + this many s; beyond, it is below 1e-20.
_RHO_SPAN_STDS = 10.0
#: Gaussian draws of the Monte Carlo pair repulsion.
MONTE_CARLO_DRAWS = 400_000


def monte_carlo_pair_repulsion(
    gap_m: float, task: str = "clustering", draws: int = MONTE_CARLO_DRAWS, seed: int = 0
) -> float:
    """``score(1).x − score(0).x`` at t = 0.01 of two hard discs alone (no walls, no other
    balls) side by side ``gap_m`` metres apart, by Monte Carlo: ``E[x₀ − x | x] / σ²`` over
    Gaussian draws of the clean pair ``x₀ = x + σ z`` that do not overlap. An estimate
    independent of :class:`PairSupportField`'s quadrature, which it checks."""
    from dualgf.fields.sde import FIELD_T, marginal_std
    from dualgf.tasks import get_task

    info = get_task(task)
    radius, scale = float(info.config["ball_radius"]), info.position_scale
    std = float(marginal_std(FIELD_T))
    half = (2 * radius + gap_m) / scale / 2
    z = np.random.default_rng(seed).standard_normal((draws, 4)) * std
    clean = z + np.array([-half, 0.0, half, 0.0])
    apart = np.hypot(*(clean[:, 2:] - clean[:, :2]).T) > 2 * radius / scale
    return float((z[apart, 2].mean() - z[apart, 0].mean()) / std**2)


@cache
def _pair_term_slope(contact: float, s: float) -> tuple[np.ndarray, np.ndarray]:
    """``(ρ grid, φ′(ρ))`` of ``φ(ρ) = log(1 − P(‖ρe + s n‖ < contact))`` (cached: a few
    seconds to build)."""
    rho = torch.arange(0.0, contact + _RHO_SPAN_STDS * s, _RHO_STEP, dtype=torch.float64)
    # Rice density of ‖ρe + s n‖ at radius q, with the Bessel function scaled (i0e) so
    # nothing overflows: q/s² · exp(−(q − ρ)²/(2s²)) · i0e(qρ/s²).
    q = torch.linspace(0.0, contact, _QUADRATURE_POINTS, dtype=torch.float64)
    inside = torch.empty_like(rho)
    for chunk in torch.split(torch.arange(rho.numel()), 2048):
        r = rho[chunk, None]
        density = (
            q / s**2 * torch.exp(-((q - r) ** 2) / (2 * s**2)) * torch.special.i0e(q * r / s**2)
        )
        inside[chunk] = torch.trapezoid(density, q, dim=1)
    log_apart = torch.log1p(-inside.clamp(max=1.0 - 1e-15)).numpy()
    return rho.numpy(), np.gradient(log_apart, _RHO_STEP)


class PairSupportField:
    """The second-virial smoothed support score of hard balls; ``float32 (B, 3N) -> (B, 2N)``.

    Reads states of the ball layout (``[x_i, y_i, c_i]`` per ball, positions normalised by
    the family's position scale) with any ball count.

    Args:
        task: a ball task, for the radius, the scale and the box (default: Clustering; every
            ball task shares them).
        t: noise level (default: the planner's, 0.01).
    """

    def __init__(self, task: str = "clustering", t: float | None = None) -> None:
        from dualgf.fields.sde import FIELD_T, marginal_std
        from dualgf.tasks import get_task

        t = FIELD_T if t is None else float(t)
        if not (math.isfinite(t) and 0.0 < t <= 1.0):
            raise InvalidInputError(f"t must be in (0, 1], got {t!r}")
        info = get_task(task)
        if info.family != "balls":
            raise InvalidInputError(f"PairSupportField needs a ball task, got {task!r}")
        scale = info.position_scale
        self.t = t
        self.noise_std = float(marginal_std(t))
        self.contact = 2.0 * float(info.config["ball_radius"]) / scale
        # Ball centres lie within ±(wall − radius), which is the position scale: ±1.
        self.half_width = (
            float(info.config["wall_bound"]) - float(info.config["ball_radius"])
        ) / scale
        self._rho, self._slope = _pair_term_slope(self.contact, math.sqrt(2.0) * self.noise_std)
        self.metadata: dict[str, Any] = {
            "field": "pair-exact",
            "kind": "support",
            "t": t,
            "noise_std": self.noise_std,
            "any_count": True,
        }

    def pair_slope(self, distance: np.ndarray) -> np.ndarray:
        """``φ′`` at pair distances (normalised units): how hard a pair is pushed apart."""
        return np.interp(distance, self._rho, self._slope, right=0.0)

    def wall_slope(self, x: np.ndarray) -> np.ndarray:
        """``w′`` per coordinate: the push of the walls on one centre."""
        sigma, half = self.noise_std, self.half_width
        x = torch.as_tensor(np.asarray(x, dtype=np.float64))
        upper, lower = (half - x) / sigma, (-half - x) / sigma
        mass = torch.special.ndtr(upper) - torch.special.ndtr(lower)
        gauss = lambda z: torch.exp(-0.5 * z**2) / math.sqrt(2 * math.pi)  # noqa: E731
        return ((gauss(lower) - gauss(upper)) / sigma / mass.clamp(min=1e-300)).numpy()

    def __call__(self, states: np.ndarray) -> np.ndarray:
        states = as_float32(states, "states", (None, None))
        if states.shape[1] % 3:
            raise InvalidInputError(
                f"ball states have 3 entries per ball, got width {states.shape[1]}"
            )
        balls = states.reshape(len(states), -1, 3)[:, :, :2].astype(np.float64)
        diff = balls[:, :, None, :] - balls[:, None, :, :]
        distance = np.sqrt((diff**2).sum(-1))
        n = balls.shape[1]
        distance[:, np.arange(n), np.arange(n)] = np.inf
        push = self.pair_slope(distance) / np.maximum(distance, 1e-12)
        score = (push[..., None] * diff).sum(axis=2) + self.wall_slope(balls)
        return np.ascontiguousarray(score.reshape(len(states), -1), dtype=np.float32)

    def __repr__(self) -> str:
        return f"PairSupportField(t={self.t})"
