"""Policy and critic features with the score networks' feature extraction (paper App. C.4).

SB3 ``BaseFeaturesExtractor`` subclasses, one per task family, found by the family's
``policy_features`` name in :data:`FEATURES`; SB3's actor and critic put their own MLP heads
on top (each with its own extractor).

* :class:`NavigationFeatures`, built like :class:`dualgf.fields.NavigationScoreNet` without
  the noise level: the agent position, the goal as ``[g, g − s_a]``, and each obstacle
  together with the agent's offset from it (world and obstacle frame, and its length)
  through one shared encoder, pooled by sum and max. The features are
  ``[f_a, f_g, Σ h_i, max h_i]``.
* :class:`BallFeatures`, built like :class:`dualgf.fields.BallScoreNet` without the noise
  level: each ball's position and class embedding, then EdgeConv layers with max
  aggregation over the complete graph. The features are the positions and every ball's
  node features in the state's ball order (the action has one velocity per ball, so the
  heads need to know which ball is which), and their max over balls.
"""

from __future__ import annotations

import torch
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from dualgf.errors import InvalidInputError, UnsupportedError
from dualgf.families.balls.networks import BALL_NUM_CLASSES, DenseEdgeConv, parse_ball_layout
from dualgf.layout import StateLayout

__all__ = [
    "BALL_FEATURE_HIDDEN",
    "BALL_FEATURE_LAYERS",
    "FEATURES",
    "FEATURE_HIDDEN",
    "BallFeatures",
    "NavigationFeatures",
    "get_features",
]

#: Width of the encoders. Ours: the shipped target network's width.
FEATURE_HIDDEN: int = 64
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


def _mlp(inputs: int, hidden: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(inputs, hidden), nn.SiLU(), nn.Linear(hidden, hidden), nn.SiLU())


class NavigationFeatures(BaseFeaturesExtractor):
    """Features of a Navigation/Tracking state ``[agent | goal | obstacle_0 .. obstacle_{N-1}]``.

    Args:
        observation_space: the normalised states' space.
        layout: the task's state layout signature (``TaskInfo.layout.signature``).
        hidden: encoder width.
    """

    def __init__(
        self, observation_space: spaces.Box, layout: str, hidden: int = FEATURE_HIDDEN
    ) -> None:
        parsed = StateLayout.parse(layout)
        names = [s.name for s in parsed.segments]
        if names[:2] != ["agent", "goal"] or not all(n.startswith("obstacle") for n in names[2:]):
            raise UnsupportedError(
                f"NavigationFeatures reads agent, goal, obstacles; got {layout!r}"
            )
        widths = {s.width for s in parsed.segments[2:]}
        if len(widths) > 1:
            raise UnsupportedError(f"obstacle segments of different widths in {layout!r}")
        self.num_obstacles = len(names) - 2
        self.obstacle_dim = widths.pop() if widths else 0
        super().__init__(
            observation_space, features_dim=hidden * (2 + 2 * (self.num_obstacles > 0))
        )
        self.agent_encoder = _mlp(2, hidden)
        self.goal_encoder = _mlp(4, hidden)
        # obstacle block, offset (2), its length, offset in the obstacle's frame (2)
        self.obstacle_encoder = _mlp(self.obstacle_dim + 5, hidden)

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        agent = observations[:, :2]
        goal = observations[:, 2:4]
        feats = [self.agent_encoder(agent), self.goal_encoder(torch.cat([goal, goal - agent], 1))]
        if self.num_obstacles > 0:
            obs = observations[:, 4 : 4 + self.num_obstacles * self.obstacle_dim].reshape(
                -1, self.num_obstacles, self.obstacle_dim
            )
            rel = agent[:, None, :] - obs[:, :, :2]
            sin, cos = obs[:, :, 2:3], obs[:, :, 3:4]
            rx, ry = rel[:, :, 0:1], rel[:, :, 1:2]
            frame = torch.cat([cos * rx + sin * ry, cos * ry - sin * rx], dim=-1)
            h = self.obstacle_encoder(
                torch.cat(
                    [obs, rel, torch.linalg.vector_norm(rel, dim=-1, keepdim=True), frame], -1
                )
            )
            feats += [h.sum(dim=1), h.amax(dim=1)]
        return torch.cat(feats, dim=1)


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


#: The features extractors by the name a family declares (``TaskFamily.policy_features``).
FEATURES: dict[str, type[BaseFeaturesExtractor]] = {
    "navigation": NavigationFeatures,
    "balls": BallFeatures,
}


def get_features(name: str) -> type[BaseFeaturesExtractor]:
    """The features extractor called ``name``."""
    if name not in FEATURES:
        raise UnsupportedError(f"no policy features {name!r}; known: {', '.join(FEATURES)}")
    return FEATURES[name]
