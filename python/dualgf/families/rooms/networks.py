"""Graph score network for Room Rearrangement (paper App. C.1; TarGF's
``CondScoreModelGNN``, reference notes §6), on padded room states.

Per object slot the state holds its pose ``(x, y, ψ/π)`` (agent), its shape
``(2w/b − 1, 2d/b − 1, label)`` and a presence entry (``dualgf_sim::rooms::encoding``);
the room segment holds both half extents over the larger one. As the reference:

* an initial encoder ``MLP(pose 4 + size 2 → H → H)``, the pose read as
  ``(x, y, sin ψ, cos ψ)``, so the angle enters through periodic features (denoising score
  matching on ψ then learns the score of the wrapped perturbed density);
* a wall encoder ``MLP(1 → E → E)`` of ``tanh(half_width / half_depth)``, the noise level
  as Gaussian Fourier features and a linear layer, and (target field only) a class
  embedding ``Embedding(10, E)``; their concatenation is the condition fed, with the node
  features, to each of two EdgeConv layers (max aggregation) on the complete graph;
* three outputs per object (``x, y, ψ/π``), divided by σ(t).

Padding slots send no messages, receive none, and score 0.
"""

from __future__ import annotations

from typing import Any, ClassVar, Final

import torch
from torch import Tensor, nn

from dualgf.errors import InvalidInputError
from dualgf.fields.constants import FOURIER_SCALE, KINDS, SIGMA, STD_EPS
from dualgf.fields.layers import GaussianFourierProjection
from dualgf.fields.registry import register_network
from dualgf.fields.sde import marginal_std_tensor
from dualgf.layout import StateLayout

__all__ = ["ROOM_NUM_LABELS", "ROOM_SLOTS", "MaskedEdgeConv", "RoomScoreNet", "room_layout"]

#: Object slots of a room state (``dualgf_sim::rooms::encoding::MAX_OBJECTS``).
ROOM_SLOTS: Final[int] = 8
#: Object classes (TarGF's ``bedroom_type_mapping``).
ROOM_NUM_LABELS: Final[int] = 10
#: Hidden width and embedding width (TarGF: hidden 128, embed 64).
ROOM_HIDDEN_DIM: Final[int] = 128
ROOM_EMBED_DIM: Final[int] = 64
_ROOM, _SLOT = 3, 7


def room_layout() -> str:
    """The layout signature of a room state (the core's ``rooms::encoding::layout``)."""
    slots = ",".join(f"*object{i}:3,shape{i}:3,?present{i}:1" for i in range(ROOM_SLOTS))
    return f"room:{_ROOM},{slots}"


class MaskedEdgeConv(nn.Module):
    """EdgeConv on the complete graph of the present nodes: ``out_i = max_{j ≠ i, j present}
    MLP([h_i, h_j − h_i])`` (0 for a node without a present neighbour)."""

    def __init__(self, in_dim: int, hidden_dim: int, out_dim: int) -> None:
        super().__init__()
        self.in_dim = in_dim
        self.first = nn.Linear(2 * in_dim, hidden_dim)
        self.second = nn.Linear(hidden_dim, out_dim)

    def forward(self, h: Tensor, present: Tensor) -> Tensor:
        n = h.shape[1]
        w_i, w_d = self.first.weight[:, : self.in_dim], self.first.weight[:, self.in_dim :]
        node_i = nn.functional.linear(h, w_i - w_d, self.first.bias)
        node_j = nn.functional.linear(h, w_d)
        pair = torch.relu(node_i[:, :, None, :] + node_j[:, None, :, :])
        msg = self.second(pair)  # [B, N(i), N(j), out]
        eye = torch.eye(n, dtype=torch.bool, device=h.device)[None]
        allowed = present[:, None, :] & ~eye  # [B, N(i), N(j)]
        msg = msg.masked_fill(~allowed[..., None], float("-inf"))
        out = torch.max(msg, dim=2).values
        return torch.where(allowed.any(dim=2)[..., None], out, torch.zeros_like(out))


class RoomScoreNet(nn.Module):
    """Score network ``Φ(s, t) -> ∇_{poses} log p_t(s)`` for Room Rearrangement (App. C.1).

    Input ``states`` [B, 59] (:func:`room_layout`) and ``t`` [B]; output [B, 24], three per
    slot, zero on padding.

    Args:
        kind: ``'target'`` or ``'support'``; the support network reads no class (d62e96c's
            ``mode='support'``), the target one does (``use_labels`` overrides).
        hidden_dim, embed_dim: widths (TarGF: 128, 64).
        fourier_scale: std of the fixed Fourier frequencies of t.
        sigma: σ of the VE-SDE, for the output scaling 1 / σ(t).
    """

    use_labels: Final[bool]
    sigma: Final[float]
    NETWORK_NAME: ClassVar[str] = "room-gnn"

    def __init__(
        self,
        kind: str = "target",
        *,
        use_labels: bool | None = None,
        hidden_dim: int = ROOM_HIDDEN_DIM,
        embed_dim: int = ROOM_EMBED_DIM,
        fourier_scale: float = FOURIER_SCALE,
        sigma: float = SIGMA,
    ) -> None:
        super().__init__()
        if kind not in KINDS:
            raise InvalidInputError(f"kind must be one of {KINDS}, got {kind!r}")
        use_labels = kind == "target" if use_labels is None else use_labels
        if not isinstance(use_labels, bool):
            raise InvalidInputError(f"use_labels must be a bool, got {use_labels!r}")
        for name, value in (("hidden_dim", hidden_dim), ("embed_dim", embed_dim)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 2:
                raise InvalidInputError(f"{name} must be an int >= 2, got {value!r}")
        self.kind = kind
        self.use_labels = use_labels
        self.hidden_dim, self.embed_dim = hidden_dim, embed_dim
        self.fourier_scale, self.sigma = float(fourier_scale), float(sigma)
        self.init_encoder = nn.Sequential(
            nn.Linear(6, hidden_dim), nn.ReLU(), nn.Linear(hidden_dim, hidden_dim)
        )
        self.wall_encoder = nn.Sequential(
            nn.Linear(1, embed_dim), nn.ReLU(), nn.Linear(embed_dim, embed_dim)
        )
        self.time_embed = nn.Sequential(
            GaussianFourierProjection(embed_dim, fourier_scale), nn.Linear(embed_dim, embed_dim)
        )
        self.label_embed = nn.Embedding(ROOM_NUM_LABELS, embed_dim) if use_labels else None
        condition = embed_dim * (3 if use_labels else 2)
        self.conv1 = MaskedEdgeConv(hidden_dim + condition, hidden_dim, hidden_dim)
        self.conv2 = MaskedEdgeConv(hidden_dim + condition, hidden_dim, 3)

    def options(self) -> dict[str, Any]:
        """Every keyword argument of the constructor, resolved (a field file records them)."""
        return {
            "use_labels": self.use_labels,
            "hidden_dim": self.hidden_dim,
            "embed_dim": self.embed_dim,
            "fourier_scale": self.fourier_scale,
            "sigma": self.sigma,
        }

    @classmethod
    def from_layout(cls, layout: str | StateLayout, kind: str, **kwargs: Any) -> RoomScoreNet:
        """The network for the room layout (any other is refused)."""
        signature = layout.signature if isinstance(layout, StateLayout) else layout
        if StateLayout.parse(signature).signature != room_layout():
            raise InvalidInputError(
                f"the room network reads states of layout {room_layout()!r}, got {signature!r}"
            )
        return cls(kind, **kwargs)

    def forward(self, states: Tensor, t: Tensor) -> Tensor:
        """``states`` [B, 59], ``t`` [B] -> scores of the poses [B, 24]."""
        batch = states.shape[0]
        slots = states[:, _ROOM:].reshape(batch, ROOM_SLOTS, _SLOT)
        present = slots[:, :, 6] >= 0.5
        angle = torch.pi * slots[:, :, 2]
        pose = torch.stack(
            [slots[:, :, 0], slots[:, :, 1], torch.sin(angle), torch.cos(angle)], dim=-1
        )
        h = self.init_encoder(torch.cat([pose, slots[:, :, 3:5]], dim=-1))
        aspect = torch.tanh(states[:, 0:1] / states[:, 1:2].clamp(min=1e-6))
        parts = [self.wall_encoder(aspect), self.time_embed(t)]
        condition = torch.cat(parts, dim=-1)[:, None, :].expand(batch, ROOM_SLOTS, -1)
        if self.label_embed is not None:
            labels = slots[:, :, 5].round().long().clamp(0, ROOM_NUM_LABELS - 1)
            condition = torch.cat([self.label_embed(labels), condition], dim=-1)
        h = torch.relu(self.conv1(torch.cat([h, condition], dim=-1), present))
        h = self.conv2(torch.cat([h, condition], dim=-1), present)  # [B, 8, 3]
        std = marginal_std_tensor(t, self.sigma) + STD_EPS
        h = h * present[..., None] / std[:, None, None]
        return h.reshape(batch, 3 * ROOM_SLOTS)


@register_network("room-gnn")
def _room_gnn(layout: str | StateLayout, kind: str, **options: Any) -> nn.Module:
    return RoomScoreNet.from_layout(layout, kind, **options)
