"""The learned baselines' features extractor for Room Rearrangement: :class:`RoomFeatures`,
built like the room score network (:class:`dualgf.families.rooms.networks.RoomScoreNet`)
without the noise level, on the padded state: each slot's pose ``(x, y, sin ψ, cos ψ)`` and
size through an encoder, its class embedding, then a masked EdgeConv over the present objects
(padding sends and receives nothing). The features are the room's entries, every slot's pose
and presence and node features in slot order (the action has one ``(vx, vy, ω)`` per slot, so
the heads need to know which object is which; padding slots' features are 0), and their max
over the present objects."""

from __future__ import annotations

import torch
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from dualgf.errors import InvalidInputError
from dualgf.layout import StateLayout

from .networks import ROOM_NUM_LABELS, ROOM_SLOTS, MaskedEdgeConv, room_layout

__all__ = ["ROOM_FEATURE_HIDDEN", "RoomFeatures"]

#: Node width of :class:`RoomFeatures` (ours, for a CPU, as the balls' 16: one SAC update runs
#: the extractor five times on a batch of 256; the score network's is 128).
ROOM_FEATURE_HIDDEN: int = 16
_ROOM, _SLOT = 3, 7


class RoomFeatures(BaseFeaturesExtractor):
    """Features of a padded room state (:func:`room_layout`, 59 entries).

    Args:
        observation_space: the normalised states' space.
        layout: the task's state layout signature (``TaskInfo.layout.signature``); only the
            room layout is accepted.
        hidden: node width.
    """

    def __init__(
        self, observation_space: spaces.Box, layout: str, hidden: int = ROOM_FEATURE_HIDDEN
    ) -> None:
        if StateLayout.parse(layout).signature != room_layout():
            raise InvalidInputError(
                f"RoomFeatures reads states of layout {room_layout()!r}, got {layout!r}"
            )
        if isinstance(hidden, bool) or not isinstance(hidden, int) or hidden < 2:
            raise InvalidInputError(f"hidden must be an int >= 2, got {hidden!r}")
        super().__init__(observation_space, features_dim=_ROOM + ROOM_SLOTS * (5 + hidden) + hidden)
        self.encoder = nn.Sequential(nn.Linear(6, hidden), nn.SiLU())
        self.label_embedding = nn.Embedding(ROOM_NUM_LABELS, hidden)
        self.conv = MaskedEdgeConv(2 * hidden, hidden, hidden)

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        batch = observations.shape[0]
        slots = observations[:, _ROOM:].reshape(batch, ROOM_SLOTS, _SLOT)
        present = slots[..., 6] >= 0.5
        angle = torch.pi * slots[..., 2]
        pose = torch.stack([slots[..., 0], slots[..., 1], angle.sin(), angle.cos()], dim=-1)
        labels = slots[..., 5].round().clamp(0, ROOM_NUM_LABELS - 1).long()
        h = torch.cat(
            [self.encoder(torch.cat([pose, slots[..., 3:5]], -1)), self.label_embedding(labels)],
            dim=-1,
        )
        h = nn.functional.silu(self.conv(h, present)) * present[..., None]
        pooled = h.masked_fill(~present[..., None], float("-inf")).amax(dim=1)
        pooled = torch.where(present.any(dim=1, keepdim=True), pooled, torch.zeros_like(pooled))
        flags = present[..., None].to(pose.dtype)
        return torch.cat(
            [
                observations[:, :_ROOM],
                (pose * flags).flatten(1),
                flags.flatten(1),
                h.flatten(1),
                pooled,
            ],
            dim=1,
        )
