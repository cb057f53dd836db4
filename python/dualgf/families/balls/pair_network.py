"""Pairwise score network for the ball support field (ours).

The support density of Ball Rearrangement is uniform over collision-free scenes: balls
inside the walls and apart from each other (App. A.2, §3). At the support examples'
packing fraction (0.16) its smoothed log-density is, to a good approximation, a sum of one
term per ball (the walls) and one term per pair (the exclusion), the second-virial
approximation of a hard-disc gas. This network has exactly that form::

    Φ(s, t)_i = [ w(x_i, t) + Σ_{j ≠ i} φ(‖x_i − x_j‖, t) · (x_i − x_j) / ‖x_i − x_j‖ ] / σ(t)

with ``w`` and ``φ`` small MLPs of the position / the pair distance and of Gaussian
Fourier features of t. Pair forces are equal and opposite by construction, and one network
reads any number of balls.

Why not the reference graph network (``ball-gnn``, App. C.1) for the support: trained on
the same examples and budget, it learns no exclusion at all. Two touching balls are pushed
apart by 0.02 (normalised score units) where the exact smoothed score gives 5.7 and this
network 5.4 (``experiments/probe_ball_support.py``; docs/reproduction/ball-fields.md). In
``ball-gnn`` a pair's distance is only reachable through differences of nonlinear
position encodings and a max over neighbours, which cannot sum signed pushes; here it is
the input.
"""

from typing import Any, ClassVar, Final

import torch
from torch import Tensor, nn

from dualgf.errors import InvalidInputError
from dualgf.fields.constants import FOURIER_SCALE, SIGMA, STD_EPS
from dualgf.fields.layers import GaussianFourierProjection
from dualgf.fields.registry import register_network
from dualgf.fields.sde import marginal_std_tensor
from dualgf.layout import StateLayout

from .networks import BALL_EMBED_DIM, BALL_HIDDEN_DIM, parse_ball_layout

__all__ = ["BallPairNet"]

#: Offset of the inverse-distance feature ``1 / (d + c)``, normalised units: about a
#: quarter of a ball diameter (0.18), so the feature is steep at contact and finite at 0.
_INVERSE_DISTANCE_OFFSET = 0.05
#: Added under the square root of a pair distance, so that coincident balls give a finite
#: direction (zero) instead of NaN.
_DISTANCE_EPS = 1e-12


class BallPairNet(nn.Module):
    """Score network ``Φ(s, t) -> ∇_pos log p_t(s)`` of a wall term and pair terms.

    Input ``states`` [B, 3N] laid out per ball as ``[x, y, class]`` (classes are read by
    nothing: the support density does not depend on them) and ``t`` [B]; output [B, 2N].

    Args:
        kind: ``'target'`` or ``'support'`` (recorded; the network suits a support field).
        hidden_dim: width of the two MLPs.
        embed_dim: width of the time features.
        fourier_scale: std of the fixed Fourier frequencies of t.
        sigma: σ of the VE-SDE, for the output scaling 1 / σ(t).
    """

    hidden_dim: Final[int]
    embed_dim: Final[int]
    sigma: Final[float]
    std_eps: Final[float]
    distance_eps: Final[float]
    inverse_distance_offset: Final[float]
    #: The registry name a field file records when the network was not built by name.
    NETWORK_NAME: ClassVar[str] = "ball-pair"

    def __init__(
        self,
        kind: str = "support",
        *,
        hidden_dim: int = BALL_HIDDEN_DIM,
        embed_dim: int = BALL_EMBED_DIM,
        fourier_scale: float = FOURIER_SCALE,
        sigma: float = SIGMA,
    ) -> None:
        super().__init__()
        for name, value in (("hidden_dim", hidden_dim), ("embed_dim", embed_dim)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InvalidInputError(f"{name} must be an int >= 1, got {value!r}")
        self.kind = kind
        self.hidden_dim = hidden_dim
        self.embed_dim = embed_dim
        self.fourier_scale = float(fourier_scale)
        self.sigma = float(sigma)
        self.std_eps = STD_EPS
        self.distance_eps = _DISTANCE_EPS
        self.inverse_distance_offset = _INVERSE_DISTANCE_OFFSET
        self.time_embed = nn.Sequential(
            GaussianFourierProjection(embed_dim, fourier_scale),
            nn.Linear(embed_dim, embed_dim),
            nn.ReLU(),
        )
        # φ: [d, d², 1/(d + c), f_t] -> a signed magnitude along x_i − x_j (positive: apart).
        self.pair_distance = nn.Linear(3, hidden_dim)
        self.pair_time = nn.Linear(embed_dim, hidden_dim, bias=False)
        self.pair_mlp = nn.Sequential(
            nn.ReLU(), nn.Linear(hidden_dim, hidden_dim), nn.ReLU(), nn.Linear(hidden_dim, 1)
        )
        # w: [x, y, f_t] -> the ball's own (wall) score.
        self.wall = nn.Sequential(
            nn.Linear(2 + embed_dim, hidden_dim),
            nn.ReLU(),
            nn.Linear(hidden_dim, hidden_dim),
            nn.ReLU(),
            nn.Linear(hidden_dim, 2),
        )

    def options(self) -> dict[str, Any]:
        """Every keyword argument of the constructor, resolved (a field file records them)."""
        return {
            "hidden_dim": self.hidden_dim,
            "embed_dim": self.embed_dim,
            "fourier_scale": self.fourier_scale,
            "sigma": self.sigma,
        }

    @classmethod
    def from_layout(cls, layout: str | StateLayout, kind: str, **kwargs: object) -> "BallPairNet":
        """Build the network for a ball layout (checked; N is read at run time)."""
        parse_ball_layout(layout)
        return cls(kind, **kwargs)  # type: ignore[arg-type]

    def forward(self, states: Tensor, t: Tensor) -> Tensor:
        """``states`` [B, 3N], ``t`` [B] -> scores of the ball positions [B, 2N]."""
        if states.dim() != 2 or states.shape[1] % 3 != 0 or states.shape[1] == 0:
            raise ValueError("BallPairNet expects states [B, 3N] laid out as x, y, class per ball")
        batch = states.shape[0]
        n = states.shape[1] // 3
        x = states.reshape(batch, n, 3)[:, :, :2]
        f_t = self.time_embed(t)  # [B, E]
        own = self.wall(torch.cat([x, f_t[:, None, :].expand(batch, n, self.embed_dim)], dim=-1))
        apart = x[:, :, None, :] - x[:, None, :, :]  # [B, i, j, 2] = x_i − x_j
        d = torch.sqrt((apart * apart).sum(-1, keepdim=True) + self.distance_eps)  # [B, N, N, 1]
        radial = torch.cat([d, d * d, 1.0 / (d + self.inverse_distance_offset)], dim=-1)
        hidden = self.pair_distance(radial) + self.pair_time(f_t)[:, None, None, :]
        magnitude = self.pair_mlp(hidden)  # [B, N, N, 1]
        not_self = ~torch.eye(n, dtype=torch.bool, device=states.device)[None, :, :, None]
        pairs = (magnitude * apart / d * not_self).sum(dim=2)  # [B, N, 2]
        std = marginal_std_tensor(t, self.sigma) + self.std_eps
        return ((own + pairs) / std[:, None, None]).reshape(batch, 2 * n)


@register_network("ball-pair")
def _ball_pair(layout: str | StateLayout, kind: str, **options: object) -> nn.Module:
    return BallPairNet.from_layout(layout, kind, **options)
