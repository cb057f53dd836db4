"""The learned baselines' features extractor for Navigation and Tracking (paper App. C.4):
:class:`NavigationFeatures`, built like the target network
(:class:`dualgf.families.navigation.networks.NavigationScoreNet`) without the noise level:
the agent position, the goal as ``[g, g − s_a]``, and each obstacle together with the
agent's offset from it (world and obstacle frame, and its length) through one shared
encoder, pooled by sum and max. The features are ``[f_a, f_g, Σ h_i, max h_i]``."""

from __future__ import annotations

import torch
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

from dualgf.errors import UnsupportedError
from dualgf.layout import StateLayout
from dualgf.learned.features import FEATURE_HIDDEN, feature_mlp

__all__ = ["NavigationFeatures"]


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
        self.agent_encoder = feature_mlp(2, hidden)
        self.goal_encoder = feature_mlp(4, hidden)
        # obstacle block, offset (2), its length, offset in the obstacle's frame (2)
        self.obstacle_encoder = feature_mlp(self.obstacle_dim + 5, hidden)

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
