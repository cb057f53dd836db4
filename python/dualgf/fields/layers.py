"""Layers the score networks of every family share."""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

from dualgf.errors import InvalidInputError

from .constants import FOURIER_DIM, FOURIER_SCALE

__all__ = ["GaussianFourierProjection"]


class GaussianFourierProjection(nn.Module):
    """``t -> [sin(2π t W), cos(2π t W)]`` with fixed W ~ N(0, scale²) (reference code)."""

    def __init__(self, embed_dim: int = FOURIER_DIM, scale: float = FOURIER_SCALE) -> None:
        super().__init__()
        if embed_dim < 2 or embed_dim % 2:
            raise InvalidInputError(f"embed_dim must be even and >= 2, got {embed_dim}")
        # A buffer, not a parameter: the frequencies are never trained.
        self.register_buffer("W", torch.randn(embed_dim // 2) * scale)

    def forward(self, t: Tensor) -> Tensor:
        """``t`` [B] -> features [B, embed_dim]."""
        proj = t[:, None] * self.W[None, :] * (2.0 * math.pi)
        return torch.cat([torch.sin(proj), torch.cos(proj)], dim=-1)
