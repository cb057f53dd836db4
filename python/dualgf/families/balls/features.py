"""The learned baselines' features extractor for Ball Rearrangement (paper App. C.4):
:class:`BallFeatures`, built like the target network
(:class:`dualgf.families.balls.networks.BallScoreNet`) without the noise level: each ball's
position and class embedding, then EdgeConv layers with max aggregation over the complete
graph. The features are the positions and every ball's node features in the state's ball
order (the action has one velocity per ball, so the heads need to know which ball is which),
and their max over balls."""

from __future__ import annotations

import torch
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from dualgf.errors import InvalidInputError
from dualgf.layout import StateLayout

from .networks import BALL_NUM_CLASSES, DenseEdgeConv, parse_ball_layout

__all__ = ["BALL_FEATURE_HIDDEN", "BALL_FEATURE_LAYERS", "BallFeatures"]

#: Node width of :class:`BallFeatures`. Ours, for a CPU: one SAC update runs the extractor
#: five times on a batch of 256 (actor, critic, critic target), three of them with a
#: backward pass; on one core a forward and backward takes 15 ms at width 16 and one layer,
#: 79 ms at width 32 and two layers, so the latter would hold training to 20 environment
#: steps per second. The reference SAC's EdgeConv uses 128 on a GPU
#: (reference-environments §3).
BALL_FEATURE_HIDDEN: int = 16
#: EdgeConv layers of :class:`BallFeatures` (ours: one, against the score network's three,
#: for the same reason).
BALL_FEATURE_LAYERS: int = 1


class BallFeatures(BaseFeaturesExtractor):
    """Features of a ball state ``[x_0, y_0, c_0, x_1, y_1, c_1, ...]`` (any ball count).

    Args:
        observation_space: the normalised states' space.
        layout: the task's state layout signature (``TaskInfo.layout.signature``).
        hidden: node width.
        layers: EdgeConv layers.
    """

    def __init__(
        self,
        observation_space: spaces.Box,
        layout: str,
        hidden: int = BALL_FEATURE_HIDDEN,
        layers: int = BALL_FEATURE_LAYERS,
    ) -> None:
        self.num_balls = parse_ball_layout(StateLayout.parse(layout))
        if layers < 1:
            raise InvalidInputError(f"layers must be >= 1, got {layers}")
        super().__init__(
            observation_space, features_dim=2 * self.num_balls + hidden * (self.num_balls + 1)
        )
        self.position_encoder = nn.Sequential(nn.Linear(2, hidden), nn.SiLU())
        self.class_embedding = nn.Embedding(BALL_NUM_CLASSES, hidden)
        self.convs = nn.ModuleList(
            DenseEdgeConv(2 * hidden if k == 0 else hidden, hidden, hidden, "silu")
            for k in range(layers)
        )

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        balls = observations.reshape(observations.shape[0], self.num_balls, 3)
        classes = balls[..., 2].round().clamp(0, BALL_NUM_CLASSES - 1).long()
        h = torch.cat([self.position_encoder(balls[..., :2]), self.class_embedding(classes)], -1)
        for conv in self.convs:
            h = torch.nn.functional.silu(conv(h))
        return torch.cat([balls[..., :2].flatten(1), h.flatten(1), h.amax(dim=1)], dim=1)
