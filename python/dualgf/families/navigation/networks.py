"""Score network for Navigation and Tracking (paper App. C.1).

Our reading of App. C.1
-----------------------
The paper encodes the agent position ``s_a`` and the noise level t into ``f_a`` and
``f_t``, encodes each obstacle ``o_i`` with one shared layer into ``f_{o_i}``, pools
them into ``f_o``, adds a goal feature ``f_g`` in the target network only, and fuses
the concatenation with "a linear fusion layer".  Taken literally, that network is
additive in the agent and obstacle features, ``Φ = A f_a(s_a, t) + B f_o(o) + ...``,
so the part of the output that depends on the agent cannot depend on where the
obstacles are: it cannot represent "move away from the obstacle next to me", which
is what the support field must express.  We therefore

* give the shared obstacle encoder the obstacle state *together with* the agent's
  position relative to that obstacle (world frame, obstacle frame when the obstacle
  block carries ``sin yaw, cos yaw`` after its position, and the centre distance) and
  the noise feature ``f_t``, so interactions are formed before pooling;
* pool with sum and max (both permutation invariant) -- the log-density of the free
  space is roughly a sum of per-obstacle terms, while max keeps the nearest
  obstacle's signal undiluted;
* make the fusion a small MLP instead of a single linear layer;
* feed the goal encoder ``[g, g − s_a]`` (when the goal has the agent's width), the
  natural coordinates of ``N(g, 0.1² I)``'s score;
* optionally (``box_half_side``; the ``navigation-box-mlp`` network) give the obstacle
  encoder each square box's *nearest-point offset*, the vector from the closest point of
  the square to the agent in the world frame, and its length: the natural coordinates of
  a box as ``g − s_a`` is the goal's. Without it the network must build the square's
  corners out of smooth functions of the centre offset, and it reads the free space's
  boundary too far off them (``experiments/clearance_reading.py``; docs/concepts/fields.md).
* optionally (``boundary_gate``; the ``navigation-gated-mlp`` network) multiply the
  output by ``exp(−(u/c)²/2)``, ``u = d/σ(t)``, ``c`` a width (1.5 in
  ``navigation-gated-mlp``), ``d`` the agent centre's distance to the
  nearest boundary of its free space (the boxes' nearest points and the arena's walls,
  less the agent radius): the smoothed uniform density's score falls off as the
  smoothing kernel does away from its boundary (``φ(u)/(σ Φ(u))`` beside one face), so
  the network learns the bounded ratio and cannot put a bias into the open.

As in the reference code the time feature is Gaussian Fourier features of t with
fixed frequencies W ~ N(0, 30²), and the output is divided by σ(t).  We use SiLU
rather than the reference's ReLU so that the field the planner follows is smooth.
"""

import math
import re
from typing import Any, ClassVar, Final

import torch
from torch import Tensor, nn

from dualgf.errors import InvalidInputError
from dualgf.fields.constants import (
    BOX_DISTANCE_EPS,
    FOURIER_DIM,
    FOURIER_SCALE,
    HIDDEN_DIM,
    KINDS,
    SIGMA,
    STD_EPS,
)
from dualgf.fields.layers import GaussianFourierProjection
from dualgf.fields.registry import register_network
from dualgf.fields.sde import marginal_std_tensor
from dualgf.layout import StateLayout

__all__ = [
    "GaussianFourierProjection",
    "NavigationScoreNet",
    "box_offset",
    "navigation_box_half_side",
    "navigation_free_space",
]

_OBSTACLE = re.compile(r"^obstacle([0-9]+)$")


def box_offset(
    bx: Tensor, by: Tensor, half: Tensor, sin: Tensor, cos: Tensor, eps: float
) -> Tensor:
    """``[e_x, e_y, |e|]`` [..., 3]: the offset of a point from the nearest point of a square of
    half side ``half`` (zero inside), in the world frame, and its length.

    ``bx, by`` [..., 1] are the point in the square's frame, whose yaw has ``sin, cos``
    [..., 1]; ``eps`` keeps the square root differentiable inside the square."""
    ex = torch.sign(bx) * (bx.abs() - half).clamp(min=0.0)
    ey = torch.sign(by) * (by.abs() - half).clamp(min=0.0)
    return torch.cat(
        [cos * ex - sin * ey, sin * ex + cos * ey, torch.sqrt(ex * ex + ey * ey + eps)], dim=-1
    )


def _mlp(in_dim: int, hidden: int, out_dim: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(in_dim, hidden), nn.SiLU(), nn.Linear(hidden, out_dim))


class NavigationScoreNet(nn.Module):
    """Conditional score network ``Φ(s, t) -> ∇_{s_a} log p_t(s)`` (paper App. C.1).

    Input ``states`` [B, d] laid out as ``[agent (d_a) | goal (d_g, optional) |
    obstacle_0 .. obstacle_{N-1} (w each)]`` and ``t`` [B]; output [B, d_a].  Each
    obstacle block starts with the obstacle's position (``d_a`` values); when
    ``d_a == 2`` and ``w >= 4`` the next two values are read as ``sin yaw, cos yaw``
    (paper App. A.1) to express the agent's position in the obstacle's frame.

    Args:
        agent_dim: d_a.
        goal_dim: d_g; 0 if the layout has no goal.
        num_obstacles: N (may be 0).
        obstacle_dim: w, width of one obstacle block.
        kind: ``'target'`` (encodes the goal) or ``'support'`` (ignores it).
        hidden_dim: width of all hidden layers.
        fourier_dim: width of the Gaussian Fourier time features.
        fourier_scale: std of their fixed frequencies.
        sigma: σ of the VE-SDE, for the output scaling 1 / σ(t).
        box_half_side: ``(base, slope)``: read each obstacle as a square whose half side is
            ``base + slope · o[4]`` (position units; ``o[4]`` the block's fifth value) and
            add its nearest-point offset and distance to the obstacle features. Needs the
            obstacle frame and ``w >= 5``. ``None`` (default): no box features.
        boundary_gate: ``(agent_radius, free_half_extent)`` (position units): multiply the
            output by ``exp(−(u/c)²/2)``, ``u = max(d, 0)/σ(t)``, where ``d`` is the smaller of
            the distance to the nearest box less ``agent_radius`` and the distance to the
            square ``|x|, |y| ≤ free_half_extent``'s edge (the agent centre's free arena).
            Needs ``box_half_side``. ``None`` (default): no gate.
        gate_width: ``c``: the gate is ``exp(−(u/c)²/2)`` (default 1, the kernel's own).
        goal_skip: add ``k(t) · (g − s_a)`` to the output (before the division by σ(t)),
            ``k(t)`` one linear map of the time features shared by every coordinate. Needs a
            target network whose goal has the agent's width. Default off.
        posterior_gate: ``σ_tar`` (position units), the std of the target ``N(g, σ_tar² I)``
            truncated to the free space: the boundary gate then reads ``d`` at the posterior
            mean ``m = (σ(t)² g + σ_tar² s_a) / (σ_tar² + σ(t)²)`` with the width
            ``c τ(t)``, ``τ² = σ_tar² σ(t)² / (σ_tar² + σ(t)²)``, and multiplies the MLP's
            output before the goal skip is added. That density smoothed at t has the score
            ``−(s_a − g) / v + (σ_tar² / v) ∇_m log P_free(m)``, ``v = σ_tar² + σ(t)²``,
            ``P_free`` the mass of ``N(m, τ² I)`` in the free space: the goal skip carries
            the first term, and the MLP only the second, which vanishes where ``m`` is
            farther than a few τ from every boundary. Needs ``boundary_gate`` and
            ``goal_skip``. ``None`` (default): the gate, if any, reads the agent.
        posterior_inputs: the MLP reads the posterior mean ``m`` in place of the agent (the
            agent encoder, the obstacle features) and not the goal (no goal encoder): the
            truncation term is a function of ``m``, t and the boxes alone, so a network
            trained where ``m`` is near the goal (every example is) reads it the same way
            where ``m`` is far from it. Needs ``posterior_gate``. Default off.
    """

    agent_dim: Final[int]
    goal_start: Final[int]
    goal_dim: Final[int]
    obstacle_start: Final[int]
    num_obstacles: Final[int]
    obstacle_dim: Final[int]
    goal_relative: Final[bool]
    obstacle_frame: Final[bool]
    box_offsets: Final[bool]
    half_side_base: Final[float]
    half_side_slope: Final[float]
    box_distance_eps: Final[float]
    boundary_gate: Final[bool]
    agent_radius: Final[float]
    free_half_extent: Final[float]
    gate_width: Final[float]
    goal_skip: Final[bool]
    posterior_gate: Final[bool]
    target_variance: Final[float]
    posterior_inputs: Final[bool]
    sigma: Final[float]
    std_eps: Final[float]
    #: The registry name a field file records when the network was not built by name.
    NETWORK_NAME: ClassVar[str] = "navigation-mlp"

    def __init__(
        self,
        agent_dim: int,
        goal_dim: int,
        num_obstacles: int,
        obstacle_dim: int,
        kind: str,
        *,
        hidden_dim: int = HIDDEN_DIM,
        fourier_dim: int = FOURIER_DIM,
        fourier_scale: float = FOURIER_SCALE,
        sigma: float = SIGMA,
        box_half_side: tuple[float, float] | None = None,
        boundary_gate: tuple[float, float] | None = None,
        gate_width: float = 1.0,
        goal_skip: bool = False,
        posterior_gate: float | None = None,
        posterior_inputs: bool = False,
    ) -> None:
        super().__init__()
        if kind not in KINDS:
            raise InvalidInputError(f"kind must be one of {KINDS}, got {kind!r}")
        for name, value, low in (
            ("agent_dim", agent_dim, 1),
            ("goal_dim", goal_dim, 0),
            ("num_obstacles", num_obstacles, 0),
            ("hidden_dim", hidden_dim, 1),
        ):
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise InvalidInputError(f"{name} must be an int >= {low}, got {value!r}")
        if num_obstacles > 0 and obstacle_dim < agent_dim:
            raise InvalidInputError(
                f"obstacle_dim ({obstacle_dim}) must be >= agent_dim ({agent_dim}): "
                "each obstacle block starts with the obstacle position"
            )
        self.kind = kind
        self.agent_dim = agent_dim
        self.goal_start = agent_dim
        self.goal_dim = goal_dim
        self.obstacle_start = agent_dim + goal_dim
        self.num_obstacles = num_obstacles
        self.obstacle_dim = obstacle_dim if num_obstacles > 0 else 0
        self.sigma = float(sigma)
        self.std_eps = STD_EPS
        self.box_distance_eps = BOX_DISTANCE_EPS
        self.goal_relative = goal_dim == agent_dim
        self.obstacle_frame = num_obstacles > 0 and agent_dim == 2 and obstacle_dim >= 4
        self.box_offsets = box_half_side is not None
        self.half_side_base, self.half_side_slope = 0.0, 0.0
        if box_half_side is not None:
            if not self.obstacle_frame or obstacle_dim < 5:
                raise InvalidInputError(
                    "box_half_side needs obstacle blocks [x, y, sin yaw, cos yaw, side, ...] "
                    f"and a 2-D agent, got agent_dim={agent_dim}, obstacle_dim={obstacle_dim}"
                )
            base, slope = (float(v) for v in box_half_side)
            if not (math.isfinite(base) and math.isfinite(slope)):
                raise InvalidInputError(f"box_half_side must be finite, got {box_half_side!r}")
            self.half_side_base, self.half_side_slope = base, slope
        self.boundary_gate = boundary_gate is not None
        self.agent_radius, self.free_half_extent = 0.0, 0.0
        if boundary_gate is not None:
            if not self.box_offsets:
                raise InvalidInputError("boundary_gate needs box_half_side (the box distances)")
            radius, extent = (float(v) for v in boundary_gate)
            if not (math.isfinite(radius) and math.isfinite(extent) and extent > 0.0):
                raise InvalidInputError(
                    f"boundary_gate must be finite with a positive extent, got {boundary_gate!r}"
                )
            self.agent_radius, self.free_half_extent = radius, extent
        finite = isinstance(gate_width, int | float) and math.isfinite(gate_width)
        if isinstance(gate_width, bool) or not (finite and gate_width > 0):
            raise InvalidInputError(f"gate_width must be a positive number, got {gate_width!r}")
        self.gate_width = float(gate_width)
        if not isinstance(goal_skip, bool):
            raise InvalidInputError(f"goal_skip must be a bool, got {goal_skip!r}")
        if goal_skip and not (kind == "target" and goal_dim == agent_dim):
            raise InvalidInputError(
                "goal_skip needs a target network whose goal has the agent's width, got "
                f"kind={kind!r}, goal_dim={goal_dim}, agent_dim={agent_dim}"
            )
        self.goal_skip = goal_skip
        self.posterior_gate = posterior_gate is not None
        self.target_variance = 0.0
        if posterior_gate is not None:
            if not (self.boundary_gate and goal_skip):
                raise InvalidInputError("posterior_gate needs boundary_gate and goal_skip")
            finite = isinstance(posterior_gate, int | float) and math.isfinite(posterior_gate)
            if isinstance(posterior_gate, bool) or not (finite and posterior_gate > 0):
                raise InvalidInputError(
                    f"posterior_gate must be a positive number, got {posterior_gate!r}"
                )
            self.target_variance = float(posterior_gate) ** 2
        self.posterior_std = None if posterior_gate is None else float(posterior_gate)
        if not isinstance(posterior_inputs, bool):
            raise InvalidInputError(f"posterior_inputs must be a bool, got {posterior_inputs!r}")
        if posterior_inputs and not self.posterior_gate:
            raise InvalidInputError("posterior_inputs needs posterior_gate")
        self.posterior_inputs = posterior_inputs
        self.dim = self.obstacle_start + num_obstacles * self.obstacle_dim
        self.hidden_dim = hidden_dim
        self.fourier_dim = fourier_dim
        self.fourier_scale = float(fourier_scale)

        self.time_embed = nn.Sequential(
            GaussianFourierProjection(fourier_dim, fourier_scale),
            nn.Linear(fourier_dim, fourier_dim),
            nn.SiLU(),
        )
        self.agent_encoder = _mlp(agent_dim, hidden_dim, hidden_dim)
        fused = hidden_dim + fourier_dim

        # None (not an empty module) when absent: no parameters in the state dict.
        self.goal_encoder = None
        if kind == "target" and goal_dim > 0 and not posterior_inputs:
            goal_in = goal_dim * 2 if self.goal_relative else goal_dim
            self.goal_encoder = _mlp(goal_in, hidden_dim, hidden_dim)
            fused += hidden_dim

        self.obstacle_encoder = None
        if num_obstacles > 0:
            # obstacle state, agent − obstacle position, its norm, [obstacle frame],
            # [nearest-point offset, its length], f_t
            obs_in = (
                obstacle_dim
                + agent_dim
                + 1
                + (2 if self.obstacle_frame else 0)
                + (3 if self.box_offsets else 0)
                + fourier_dim
            )
            self.obstacle_encoder = nn.Sequential(
                nn.Linear(obs_in, hidden_dim),
                nn.SiLU(),
                nn.Linear(hidden_dim, hidden_dim),
                nn.SiLU(),
                nn.Linear(hidden_dim, hidden_dim),
            )
            fused += 2 * hidden_dim  # sum- and max-pooled

        self.fusion = nn.Sequential(
            nn.Linear(fused, hidden_dim),
            nn.SiLU(),
            nn.Linear(hidden_dim, hidden_dim),
            nn.SiLU(),
            nn.Linear(hidden_dim, agent_dim),
        )
        # None when off, as the encoders: k(t) of the goal skip.
        self.goal_gain = nn.Linear(fourier_dim, 1) if goal_skip else None

    def options(self) -> dict[str, Any]:
        """Every keyword argument of the constructor, resolved: with the layout and the kind
        they rebuild this architecture (a field file records them; the core reads them)."""
        return {
            "hidden_dim": self.hidden_dim,
            "fourier_dim": self.fourier_dim,
            "fourier_scale": self.fourier_scale,
            "sigma": self.sigma,
            "box_half_side": (
                [self.half_side_base, self.half_side_slope] if self.box_offsets else None
            ),
            "boundary_gate": (
                [self.agent_radius, self.free_half_extent] if self.boundary_gate else None
            ),
            "gate_width": self.gate_width,
            "goal_skip": self.goal_skip,
            "posterior_gate": self.posterior_std,
            "posterior_inputs": self.posterior_inputs,
        }

    @classmethod
    def from_layout(
        cls,
        layout: str | StateLayout,
        kind: str,
        **kwargs: object,
    ) -> "NavigationScoreNet":
        """Build the network for a layout ``agent:d_a[,goal:d_g],obstacle0:w,...``.

        Keyword arguments are passed to the constructor (``hidden_dim`` etc.).
        """
        parsed = layout if isinstance(layout, StateLayout) else StateLayout.parse(layout)
        if not parsed.segments[0].agent or parsed.agent_dim != parsed.segments[0].width:
            raise InvalidInputError(
                f"NavigationScoreNet needs one leading agent segment, got {parsed.signature!r}"
            )
        rest = [(s.name, s.width) for s in parsed.segments[1:]]
        goal_dim = 0
        if rest and rest[0][0] == "goal":
            goal_dim = rest.pop(0)[1]
        widths = set()
        for i, (name, width) in enumerate(rest):
            match = _OBSTACLE.match(name)
            if match is None or int(match.group(1)) != i:
                raise InvalidInputError(
                    f"NavigationScoreNet expects layout 'agent:n[,goal:n],obstacle0:n,"
                    f"obstacle1:n,...'; segment {name!r} of {parsed.signature!r} does not fit"
                )
            widths.add(width)
        if len(widths) > 1:
            raise InvalidInputError(
                f"all obstacle segments must have the same width, got {sorted(widths)} "
                f"in {parsed.signature!r}"
            )
        obstacle_dim = widths.pop() if widths else 0
        return cls(parsed.agent_dim, goal_dim, len(rest), obstacle_dim, kind, **kwargs)  # type: ignore[arg-type]

    def forward(self, states: Tensor, t: Tensor) -> Tensor:
        """``states`` [B, d], ``t`` [B] -> score of the agent part [B, d_a]."""
        batch = states.shape[0]
        agent = states[:, : self.agent_dim]
        f_t = self.time_embed(t)
        goal = states[:, self.goal_start : self.goal_start + self.goal_dim]
        std = marginal_std_tensor(t, self.sigma)
        # The posterior mean m and its std τ (the posterior gate's), else placeholders.
        mean, tau = agent, std[:, None]
        if self.posterior_gate:
            variance = (std * std)[:, None]
            total = self.target_variance + variance
            mean = (variance * goal + self.target_variance * agent) / total
            tau = torch.sqrt(self.target_variance * variance / total)
        # The point the MLP reads: the agent, or m.
        query = mean if self.posterior_inputs else agent
        feats = [self.agent_encoder(query), f_t]

        goal_encoder = self.goal_encoder
        if goal_encoder is not None:
            goal_in = torch.cat([goal, goal - agent], dim=1) if self.goal_relative else goal
            feats.append(goal_encoder(goal_in))

        clearance: Tensor | None = None
        obstacle_encoder = self.obstacle_encoder
        if obstacle_encoder is not None:
            end = self.obstacle_start + self.num_obstacles * self.obstacle_dim
            obs = states[:, self.obstacle_start : end].reshape(
                batch, self.num_obstacles, self.obstacle_dim
            )
            rel = query[:, None, :] - obs[:, :, : self.agent_dim]
            parts = [obs, rel, torch.linalg.vector_norm(rel, dim=-1, keepdim=True)]
            if self.obstacle_frame:
                bx, by = self._in_box_frames(rel, obs)
                parts.append(torch.cat([bx, by], dim=-1))
                if self.box_offsets:
                    half = self.half_side_base + self.half_side_slope * obs[:, :, 4:5]
                    sin, cos = obs[:, :, 2:3], obs[:, :, 3:4]
                    parts.append(box_offset(bx, by, half, sin, cos, self.box_distance_eps))
                    if self.boundary_gate and not self.posterior_gate:
                        clearance = self._gate_clearance(agent, bx, by, half)
            parts.append(f_t[:, None, :].expand(batch, self.num_obstacles, f_t.shape[1]))
            h = obstacle_encoder(torch.cat(parts, dim=-1))
            feats.append(h.sum(dim=1))
            feats.append(h.amax(dim=1))

        out = self.fusion(torch.cat(feats, dim=1))
        if self.posterior_gate:
            # ∇ log P_free(m) is read at the posterior mean m, over a width τ(t).
            u = self._clearance_at(mean, states) / (self.gate_width * tau)
            out = out * torch.exp(-0.5 * u * u)
        goal_gain = self.goal_gain
        if goal_gain is not None:
            out = out + goal_gain(f_t) * (goal - agent)
        if clearance is not None:
            u = clearance / (self.gate_width * std[:, None])
            out = out * torch.exp(-0.5 * u * u)
        return out / (std + self.std_eps)[:, None]

    def _in_box_frames(self, rel: Tensor, obs: Tensor) -> tuple[Tensor, Tensor]:
        """``rel`` [B, N, 2] (agent − obstacle position) in each obstacle's frame, whose yaw
        has ``sin, cos`` after the position in ``obs`` [B, N, w]: ``(bx, by)``, [B, N, 1]
        each."""
        sin, cos = obs[:, :, 2:3], obs[:, :, 3:4]
        rx, ry = rel[:, :, 0:1], rel[:, :, 1:2]
        return cos * rx + sin * ry, cos * ry - sin * rx

    def _gate_clearance(self, agent: Tensor, bx: Tensor, by: Tensor, half: Tensor) -> Tensor:
        """[B, 1]: the agent centre's distance to its free space's nearest boundary (the
        boxes less the agent radius, the arena's edge), 0 outside it; ``bx, by, half``
        [B, N, 1] are the agent in each box's frame and the boxes' half sides."""
        ex = (bx.abs() - half).clamp(min=0.0)
        ey = (by.abs() - half).clamp(min=0.0)
        to_box = torch.sqrt(ex * ex + ey * ey).amin(dim=1) - self.agent_radius
        to_wall = (self.free_half_extent - agent.abs()).amin(dim=1, keepdim=True)
        return torch.minimum(to_box, to_wall).clamp(min=0.0)

    def _clearance(self, states: Tensor) -> Tensor:
        """The boundary gate's distance ([B, 1], position units) for ``states`` [B, d]."""
        return self._clearance_at(states[:, : self.agent_dim], states)

    def _clearance_at(self, agent: Tensor, states: Tensor) -> Tensor:
        """[B, 1]: the free-space distance of the points ``agent`` [B, d_a] among the boxes of
        ``states`` [B, d] (the boundary gate's)."""
        end = self.obstacle_start + self.num_obstacles * self.obstacle_dim
        obs = states[:, self.obstacle_start : end].reshape(
            -1, self.num_obstacles, self.obstacle_dim
        )
        bx, by = self._in_box_frames(agent[:, None, :] - obs[:, :, : self.agent_dim], obs)
        half = self.half_side_base + self.half_side_slope * obs[:, :, 4:5]
        return self._gate_clearance(agent, bx, by, half)


def _default(options: dict[str, object], key: str, value: Any) -> None:
    """``options[key] = value()`` where the caller gave none: a field file gives every option,
    and its network is then built without reading the task's configuration."""
    if key not in options:
        options[key] = value()


@register_network("navigation-mlp")
def _navigation_mlp(layout: str | StateLayout, kind: str, **options: object) -> nn.Module:
    return NavigationScoreNet.from_layout(layout, kind, **options)


def navigation_box_half_side() -> tuple[float, float]:
    """``(base, slope)`` of the half side of Navigation's boxes in normalised position units,
    from the side encoding ``[side_min, side_max] -> [-1, 1]`` (App. A.1; ``config.rs``)."""
    from dualgf.tasks import get_task  # the core's config; not needed to load a network

    config = get_task("navigation-dynamic").config
    low, high = float(config["obstacle_side_min"]), float(config["obstacle_side_max"])
    scale = float(config["position_scale"])
    return (low + high) / 4.0 / scale, (high - low) / 4.0 / scale


@register_network("navigation-box-mlp")
def _navigation_box_mlp(layout: str | StateLayout, kind: str, **options: object) -> nn.Module:
    _default(options, "box_half_side", navigation_box_half_side)
    return NavigationScoreNet.from_layout(layout, kind, **options)


def navigation_free_space() -> tuple[float, float]:
    """``(agent_radius, free_half_extent)`` of Navigation in normalised position units: the
    agent's radius and the half extent of the square its centre may occupy (the arena's
    inner half extent less the radius; ``config.rs``)."""
    from dualgf.tasks import get_task

    config = get_task("navigation-dynamic").config
    scale = float(config["position_scale"])
    radius = float(config["agent_radius"]) / scale
    return radius, float(config["arena_half_extent"]) / scale - radius


@register_network("navigation-goal-mlp")
def _navigation_goal_mlp(layout: str | StateLayout, kind: str, **options: object) -> nn.Module:
    options.setdefault("goal_skip", kind == "target")
    return NavigationScoreNet.from_layout(layout, kind, **options)


#: The gate width ``c`` of ``navigation-gated-mlp`` (ours): of 1, 1.5 and 2 (width 64, 20k
#: steps; docs/concepts/fields.md), 1 shrank the field 1–3 cm from boxes to 0.63× the
#: exact one and 2 left 1.45 % of the wall magnitude in the open; 1.5 kept both in bounds.
NAVIGATION_GATE_WIDTH: float = 1.5


@register_network("navigation-gated-mlp")
def _navigation_gated_mlp(layout: str | StateLayout, kind: str, **options: object) -> nn.Module:
    _default(options, "box_half_side", navigation_box_half_side)
    _default(options, "boundary_gate", navigation_free_space)
    options.setdefault("gate_width", NAVIGATION_GATE_WIDTH)
    return NavigationScoreNet.from_layout(layout, kind, **options)


def navigation_target_std() -> float:
    """σ_tar of Navigation's target ``N(g, σ_tar² I)`` in normalised position units (App. A.1;
    ``config.rs``)."""
    from dualgf.tasks import get_task

    return float(get_task("navigation-dynamic").config["target_std"])


@register_network("navigation-posterior-gated-mlp")
def _navigation_posterior_gated_mlp(
    layout: str | StateLayout, kind: str, **options: object
) -> nn.Module:
    """The target network with the goal skip and the boundary gate read at the posterior
    mean (``posterior_gate``); a support network is ``navigation-gated-mlp``'s."""
    _default(options, "box_half_side", navigation_box_half_side)
    _default(options, "boundary_gate", navigation_free_space)
    options.setdefault("gate_width", NAVIGATION_GATE_WIDTH)
    if kind == "target":
        options.setdefault("goal_skip", True)
        _default(options, "posterior_gate", navigation_target_std)
    return NavigationScoreNet.from_layout(layout, kind, **options)


@register_network("navigation-posterior-mlp")
def _navigation_posterior_mlp(layout: str | StateLayout, kind: str, **options: object) -> nn.Module:
    """``navigation-posterior-gated-mlp`` whose MLP reads the posterior mean alone
    (``posterior_inputs``); a support network is ``navigation-gated-mlp``'s."""
    if kind == "target":
        options.setdefault("posterior_inputs", True)
    return _navigation_posterior_gated_mlp(layout, kind, **options)


@register_network("navigation-goal-box-mlp")
def _navigation_goal_box_mlp(layout: str | StateLayout, kind: str, **options: object) -> nn.Module:
    options.setdefault("goal_skip", kind == "target")
    _default(options, "box_half_side", navigation_box_half_side)
    return NavigationScoreNet.from_layout(layout, kind, **options)
