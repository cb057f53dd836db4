"""Graph score network for Ball Rearrangement (paper App. C.1).

App. C.1 says the Ball Rearrangement score networks are "exactly the same as the score
network of Wu et al. (2022)" (TarGF's ``ScoreModelGNN``, reference notes §2): the target
network is the variant that encodes each ball's class (used there for Clustering and
Circling+Clustering), the support network the variant without classes (Circling).  We
re-implement it with dense tensors instead of a graph library:

* the graph is fully connected without self loops over the N balls of a sample;
* three EdgeConv layers with message ``MLP([h_i, h_j − h_i])`` and max aggregation
  over ``j ≠ i``; as in the reference, the noise feature ``f_t`` is concatenated to
  the node features before the second and the third layer only;
* the output per ball is divided by σ(t).

Because N is read from the input width at run time, one network works for any number
of balls (the support field is trained on 30 balls and used on 21, paper App. A.2).

Memory: the first layer of an edge MLP is linear, so
``W [h_i, h_j − h_i] + b = (W_a − W_b) h_i + W_b h_j + b``; we compute the two per-node
products and broadcast-add them to the ``[B, N, N, hidden]`` pair tensor, never
building the ``[B, N, N, 2F]`` concatenation.  The parameters are stored exactly as a
``Linear(2F, hidden)`` on the concatenation would store them.  Self loops are excluded
by adding −inf on the diagonal together with the second layer's bias.
"""

from typing import Any, ClassVar, Final

import torch
from torch import Tensor, nn

from dualgf.errors import InvalidInputError
from dualgf.fields.constants import FOURIER_SCALE, KINDS, SIGMA, STD_EPS
from dualgf.fields.layers import GaussianFourierProjection
from dualgf.fields.registry import register_network
from dualgf.fields.sde import marginal_std_tensor
from dualgf.layout import StateLayout

__all__ = [
    "BALL_ACTIVATIONS",
    "BALL_EMBED_DIM",
    "BALL_HIDDEN_DIM",
    "BALL_NUM_CLASSES",
    "BallScoreNet",
    "DenseEdgeConv",
    "ball_layout",
    "parse_ball_layout",
]

#: Hidden width of the ball network.  Reference code (``ScoreModelGNN``, hidden_dim=64).
BALL_HIDDEN_DIM: int = 64
#: Width of the class embedding and of the time features.  Reference code (embed_dim=32).
BALL_EMBED_DIM: int = 32
#: Number of ball classes (colours).  Paper App. A.2 (3 × 7 balls).
BALL_NUM_CLASSES: int = 3
#: Activations the network accepts; "relu" is the reference's.
BALL_ACTIVATIONS: tuple[str, str] = ("relu", "silu")

#: Per-ball width of the state: x, y, class.
_BALL_WIDTH = 3


def ball_layout(num_balls: int) -> str:
    """The layout signature of a state with ``num_balls`` balls."""
    if isinstance(num_balls, bool) or not isinstance(num_balls, int) or num_balls < 1:
        raise InvalidInputError(f"num_balls must be an int >= 1, got {num_balls!r}")
    return ",".join(f"*ball{i}:2,class{i}:1" for i in range(num_balls))


def _activation(name: str, inplace: bool = False) -> nn.Module:
    if name == "relu":
        return nn.ReLU(inplace=inplace)
    if name == "silu":
        return nn.SiLU()
    raise InvalidInputError(f"activation must be one of {BALL_ACTIVATIONS}, got {name!r}")


class DenseEdgeConv(nn.Module):
    """EdgeConv on the complete graph without self loops, memory-lean dense form.

    ``h`` [B, N, F] -> [B, N, out_dim] with ``out_i = max_{j ≠ i} MLP([h_i, h_j − h_i])``
    and ``MLP = Linear(2F, hidden) -> act -> Linear(hidden, out_dim)``.  For N = 1 (no
    neighbours) the output is zeros.
    """

    in_dim: Final[int]

    def __init__(self, in_dim: int, hidden_dim: int, out_dim: int, activation: str) -> None:
        super().__init__()
        self.in_dim = in_dim
        # Weight [hidden, 2F] over the concatenation [h_i, h_j − h_i].
        self.first = nn.Linear(2 * in_dim, hidden_dim)
        # In place is safe for ReLU: its input is a fresh sum nobody else needs.
        self.act = _activation(activation, inplace=True)
        self.second = nn.Linear(hidden_dim, out_dim)

    def forward(self, h: Tensor) -> Tensor:
        batch = h.shape[0]
        n = h.shape[1]
        if n < 2:
            return h.new_zeros([batch, n, self.second.out_features])
        weight = self.first.weight
        w_i = weight[:, : self.in_dim]
        w_d = weight[:, self.in_dim :]
        node_i = torch.nn.functional.linear(h, w_i - w_d, self.first.bias)  # [B, N, H]
        node_j = torch.nn.functional.linear(h, w_d)  # [B, N, H]
        pair = node_i[:, :, None, :] + node_j[:, None, :, :]  # [B, N(i), N(j), H]
        msg = torch.nn.functional.linear(self.act(pair), self.second.weight)  # [B, N, N, out]
        # The second bias and the self-loop mask in one broadcast add, in place (the
        # matmul output is not needed for backward): cheaper than addmm + masked_fill.
        eye = torch.eye(n, dtype=torch.bool, device=h.device)[:, :, None]
        no_self = torch.zeros([n, n, 1], dtype=h.dtype, device=h.device)
        no_self = no_self.masked_fill(eye, float("-inf"))
        msg = msg.add_(self.second.bias + no_self)
        # max(dim) keeps only indices for backward (amax would keep the whole input).
        return torch.max(msg, dim=2).values


class BallScoreNet(nn.Module):
    """Score network ``Φ(s, t) -> ∇_pos log p_t(s)`` for Ball Rearrangement (App. C.1).

    Input ``states`` [B, 3N] laid out per ball as ``[x_0, y_0, c_0, x_1, y_1, c_1, ...]``
    (positions normalised to [-1, 1], ``c_i`` the class index stored as a float) and
    ``t`` [B]; output [B, 2N], columns ``2i, 2i + 1`` the score of ball i's position.
    N is taken from the input width, so one network serves any ball count.

    Args:
        kind: ``'target'`` or ``'support'``; only recorded (and the default of
            ``use_classes``).
        use_classes: encode the class of each ball (target field for Clustering and
            Circling+Clustering); default ``kind == 'target'``.
        num_classes: classes are read with ``round()`` and must lie in [0, num_classes).
        hidden_dim: width of the position encoder and the EdgeConv MLPs (reference 64).
        embed_dim: width of the class embedding and the time features (reference 32).
        fourier_scale: std of the fixed Fourier frequencies of t.
        sigma: σ of the VE-SDE, for the output scaling 1 / σ(t).
        activation: ``'relu'`` (reference) or ``'silu'`` (smooth field).
    """

    use_classes: Final[bool]
    num_classes: Final[int]
    hidden_dim: Final[int]
    embed_dim: Final[int]
    sigma: Final[float]
    std_eps: Final[float]
    #: The registry name a field file records when the network was not built by name.
    NETWORK_NAME: ClassVar[str] = "ball-gnn"

    def __init__(
        self,
        kind: str = "target",
        *,
        use_classes: bool | None = None,
        num_classes: int = BALL_NUM_CLASSES,
        hidden_dim: int = BALL_HIDDEN_DIM,
        embed_dim: int = BALL_EMBED_DIM,
        fourier_scale: float = FOURIER_SCALE,
        sigma: float = SIGMA,
        activation: str = "relu",
    ) -> None:
        super().__init__()
        if kind not in KINDS:
            raise InvalidInputError(f"kind must be one of {KINDS}, got {kind!r}")
        if use_classes is None:
            use_classes = kind == "target"
        if not isinstance(use_classes, bool):
            raise InvalidInputError(f"use_classes must be a bool, got {use_classes!r}")
        for name, value in (
            ("num_classes", num_classes),
            ("hidden_dim", hidden_dim),
            ("embed_dim", embed_dim),
        ):
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InvalidInputError(f"{name} must be an int >= 1, got {value!r}")
        if activation not in BALL_ACTIVATIONS:
            raise InvalidInputError(
                f"activation must be one of {BALL_ACTIVATIONS}, got {activation!r}"
            )
        self.kind = kind
        self.activation = activation
        self.use_classes = use_classes
        self.num_classes = num_classes
        self.hidden_dim = hidden_dim
        self.embed_dim = embed_dim
        self.fourier_scale = float(fourier_scale)
        self.sigma = float(sigma)
        self.std_eps = STD_EPS

        self.pos_encoder = nn.Sequential(
            nn.Linear(2, hidden_dim), _activation(activation), nn.Linear(hidden_dim, hidden_dim)
        )
        # None (not an empty module) when absent: no parameters in the state dict.
        self.class_encoder = None
        node_dim = hidden_dim
        if use_classes:
            self.class_encoder = nn.Sequential(
                nn.Embedding(num_classes, embed_dim),
                _activation(activation),
                nn.Linear(embed_dim, embed_dim),
            )
            node_dim += embed_dim
        self.time_embed = nn.Sequential(
            GaussianFourierProjection(embed_dim, fourier_scale),
            nn.Linear(embed_dim, embed_dim),
            _activation(activation),
        )
        self.act = _activation(activation)
        self.conv1 = DenseEdgeConv(node_dim, hidden_dim, hidden_dim, activation)
        self.conv2 = DenseEdgeConv(hidden_dim + embed_dim, hidden_dim, hidden_dim, activation)
        self.conv3 = DenseEdgeConv(hidden_dim + embed_dim, hidden_dim, 2, activation)

    def options(self) -> dict[str, Any]:
        """Every keyword argument of the constructor, resolved (a field file records them)."""
        return {
            "use_classes": self.use_classes,
            "num_classes": self.num_classes,
            "hidden_dim": self.hidden_dim,
            "embed_dim": self.embed_dim,
            "fourier_scale": self.fourier_scale,
            "sigma": self.sigma,
            "activation": self.activation,
        }

    @classmethod
    def from_layout(cls, layout: str | StateLayout, kind: str, **kwargs: object) -> "BallScoreNet":
        """Build the network for a layout ``*ball0:2,class0:1,*ball1:2,class1:1,...``.

        The layout fixes nothing in the network (N is read at run time); it is checked
        so that a field is not built for a state it cannot read.  Keyword arguments go
        to the constructor; ``use_classes`` defaults to ``kind == 'target'``.
        """
        parse_ball_layout(layout)
        return cls(kind, **kwargs)  # type: ignore[arg-type]

    def forward(self, states: Tensor, t: Tensor) -> Tensor:
        """``states`` [B, 3N], ``t`` [B] -> scores of the ball positions [B, 2N]."""
        if states.dim() != 2 or states.shape[1] % 3 != 0 or states.shape[1] == 0:
            raise ValueError("BallScoreNet expects states [B, 3N] laid out as x, y, class per ball")
        batch = states.shape[0]
        n = states.shape[1] // 3
        balls = states.reshape(batch, n, 3)
        h = self.pos_encoder(balls[:, :, :2])
        class_encoder = self.class_encoder
        if class_encoder is not None:
            classes = balls[:, :, 2].round().long()
            if classes.numel() > 0 and (
                bool(classes.min() < 0) or bool(classes.max() >= self.num_classes)
            ):
                raise ValueError("BallScoreNet: a ball class lies outside [0, num_classes)")
            h = torch.cat([h, class_encoder(classes)], dim=-1)
        f_t = self.time_embed(t)[:, None, :].expand(batch, n, self.embed_dim)
        h = self.act(self.conv1(h))
        h = self.act(self.conv2(torch.cat([h, f_t], dim=-1)))
        h = self.conv3(torch.cat([h, f_t], dim=-1))  # [B, N, 2]
        std = marginal_std_tensor(t, self.sigma) + self.std_eps
        return (h / std[:, None, None]).reshape(batch, 2 * n)


def parse_ball_layout(layout: str | StateLayout) -> int:
    """Check a ball layout (``*ball{i}:2,class{i}:1`` for i = 0..N-1, N >= 1) and return
    its number of balls N."""
    parsed = layout if isinstance(layout, StateLayout) else StateLayout.parse(layout)
    expected = StateLayout.parse(ball_layout(len(parsed.segments) // 2 or 1))
    if parsed.segments != expected.segments:
        raise InvalidInputError(
            f"ball layout {parsed.signature!r} is not '*ball<i>:2,class<i>:1' repeated for "
            "i = 0..N-1"
        )
    return len(parsed.segments) // 2


@register_network("ball-gnn")
def _ball_gnn(layout: str | StateLayout, kind: str, **options: object) -> nn.Module:
    return BallScoreNet.from_layout(layout, kind, **options)
