"""The variance-exploding SDE of the score networks (paper App. C.1, Eq. 16).

The forward SDE is ``ds = σ^t dw`` for t in [0, 1], whose perturbation kernel is
``p_0t(s(t) | s(0)) = N(s(0), (σ^{2t} − 1) / (2 ln σ) · I)``.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

from .constants import FIELD_T, SIGMA, T_EPS

__all__ = [
    "FIELD_T",
    "SIGMA",
    "T_EPS",
    "diffusion",
    "marginal_std",
    "marginal_std_tensor",
]


def marginal_std_tensor(t: Tensor, sigma: float = SIGMA) -> Tensor:
    """Standard deviation of ``p_0t`` at times ``t``.

    Computes ``sqrt((σ^{2t} − 1) / (2 ln σ))`` with ``expm1`` so that it stays
    accurate for small t.
    """
    log_sigma = math.log(sigma)
    return torch.sqrt(torch.expm1(2.0 * log_sigma * t) / (2.0 * log_sigma))


def marginal_std(t: float | Tensor, sigma: float = SIGMA) -> float | Tensor:
    """``σ(t) = sqrt((σ^{2t} − 1) / (2 ln σ))``; a float for a float, a tensor for a tensor.

    Examples: ``marginal_std(0.01) ≈ 0.1016``, ``marginal_std(1.0) ≈ 9.845``.
    """
    if isinstance(t, Tensor):
        return marginal_std_tensor(t, sigma)
    log_sigma = math.log(sigma)
    return math.sqrt(math.expm1(2.0 * log_sigma * float(t)) / (2.0 * log_sigma))


def diffusion(t: float | Tensor, sigma: float = SIGMA) -> float | Tensor:
    """Diffusion coefficient ``g(t) = σ^t``; a float for a float, a tensor for a tensor."""
    if isinstance(t, Tensor):
        return torch.pow(torch.as_tensor(sigma, dtype=t.dtype, device=t.device), t)
    return float(sigma) ** float(t)
