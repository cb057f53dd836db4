"""Image-conditioned score networks for Navigation and Tracking (paper App. D.4, Fig. 14).

D.4: both networks "take an image ``O_t ∈ R^{64×64×3}`` and an agent-state ``s_a``"; "the
image is simply encoded by three layers of CNN and then reshaped to a feature vector",
concatenated with the agent's features "to be fed into a final output linear layer". The
condition is the picture only: the target network sees the goal as the green disc, never
as numbers (:mod:`dualgf.families.navigation.images` says what a picture shows).

The networks read the same states as the state-based ones (``[agent | goal | obstacles]``)
and draw each state's picture in the core, so every planner, trainer and field file takes
them as they are; :meth:`ImageScoreNet.score_images` reads pictures given directly. A
picture is encoded once per scene: in a batch, each distinct scene once; in inference, the
encodings of the last call are kept and a scene whose condition did not change is not
encoded again (per episode; in Tracking when the goal is re-drawn), so a planner step costs
the agent-conditioned head only.

Our reading of D.4 (``navigation-image``; the literal one is ``navigation-image-d4``)
------------------------------------------------------------------------------------
* A linear output layer over ``[f_image, f_agent, f_t]`` is additive: the part of the score
  that depends on the agent cannot depend on the picture, so the support network could not
  say "move away from the box next to me" in a scene it does not know. As for the
  state-based network (App. C.1, ``networks.py``), the fusion is a small MLP.
* Besides the global vector, the three convolution maps are read at the agent's position
  (bilinear, ``grid_sample``): local features of what lies around the agent within each
  layer's receptive field (5, 13 and 21 pixels). A convolution reads a box the same way
  wherever it is, so what the support network learns beside one box holds beside any.
* Two coordinate channels (x, y in ``[-1, 1]``) join the RGB input (CoordConv, Liu et al.,
  2018): a goal disc's position is then a linear read-out of the first layer, where plain
  convolutions would have to build it from the flattening alone.
As everywhere, Gaussian Fourier time features, SiLU, and the output divided by σ(t).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Final

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from dualgf.errors import InvalidInputError, ShapeError
from dualgf.fields.constants import FOURIER_DIM, FOURIER_SCALE, KINDS, SIGMA, STD_EPS
from dualgf.fields.layers import GaussianFourierProjection
from dualgf.fields.registry import register_network
from dualgf.fields.sde import marginal_std_tensor
from dualgf.layout import StateLayout

from .images import (
    IMAGE_CHANNELS,
    IMAGE_SIZE,
    VIEW_HALF_EXTENT,
    check_images,
    picture_clearances,
    state_images,
)

__all__ = ["ImageScoreNet"]
#: Hidden width of the image networks (ours).
IMAGE_HIDDEN_DIM = 128
#: Channels of the three convolution layers (ours; D.4 gives "three layers of CNN").
CONV_CHANNELS: tuple[int, int, int] = (16, 32, 32)


def _layout_parts(layout: str | StateLayout) -> tuple[StateLayout, int]:
    parsed = layout if isinstance(layout, StateLayout) else StateLayout.parse(layout)
    names = [s.name for s in parsed.segments]
    if (
        names[:2] != ["agent", "goal"]
        or parsed.agent_dim != 2
        or not all(n == f"obstacle{i}" for i, n in enumerate(names[2:]))
    ):
        raise InvalidInputError(
            f"image networks read Navigation states 'agent:2,goal:2,obstacle0:5,...', got "
            f"{parsed.signature!r}"
        )
    return parsed, parsed.dim


class ImageScoreNet(nn.Module):
    """``Φ(s_a, O, t) -> ∇_{s_a} log p_t``: a score network conditioned on a scene's picture.

    Args:
        layout: the Navigation state layout (the pictures are drawn from its condition).
        kind: ``'target'`` (the picture shows the goal) or ``'support'`` (it does not).
        hidden_dim: width of the image vector and of the fusion.
        fourier_dim: width of the Gaussian Fourier time features.
        fourier_scale: std of their fixed frequencies.
        sigma: σ of the VE-SDE (the output is divided by σ(t)).
        position_scale: metres per normalised unit of the agent's position (to place it on
            the picture).
        local_features: read the convolution maps at the agent (ours; see the module doc).
        fusion: ``"mlp"`` (ours) or ``"linear"`` (D.4's output layer).
        coordinates: add the coordinate channels (ours).
        boundary_gate: ``(r, c)``: multiply the output by ``exp(−(u/c)²/2)``, ``u = max(d −
            r, 0)/σ(t)``, ``d`` the picture's clearance at the agent (metres, from
            :func:`picture_clearances`), ``r`` the agent's radius (ours;
            ``navigation-image-gated``). ``None`` (default): no gate.
    """

    dim: Final[int]
    sigma: Final[float]
    #: The registry name a field file records when the network was not built by name.
    NETWORK_NAME: ClassVar[str] = "navigation-image"

    def __init__(
        self,
        layout: str | StateLayout,
        kind: str,
        *,
        hidden_dim: int = IMAGE_HIDDEN_DIM,
        fourier_dim: int = FOURIER_DIM,
        fourier_scale: float = FOURIER_SCALE,
        sigma: float = SIGMA,
        position_scale: float,
        local_features: bool = True,
        fusion: str = "mlp",
        coordinates: bool = True,
        boundary_gate: tuple[float, float] | None = None,
    ) -> None:
        super().__init__()
        if kind not in KINDS:
            raise InvalidInputError(f"kind must be one of {KINDS}, got {kind!r}")
        if fusion not in ("mlp", "linear"):
            raise InvalidInputError(f"fusion must be 'mlp' or 'linear', got {fusion!r}")
        if isinstance(hidden_dim, bool) or not isinstance(hidden_dim, int) or hidden_dim < 1:
            raise InvalidInputError(f"hidden_dim must be an int >= 1, got {hidden_dim!r}")
        parsed, self.dim = _layout_parts(layout)
        self.layout_signature = parsed.signature
        self.kind = kind
        self.hidden_dim = hidden_dim
        self.fourier_dim = fourier_dim
        self.fourier_scale = float(fourier_scale)
        self.sigma = float(sigma)
        self.position_scale = float(position_scale)
        self.local_features = bool(local_features)
        self.fusion = fusion
        self.coordinates = bool(coordinates)
        self.boundary_gate: tuple[float, float] | None = None
        if boundary_gate is not None:
            radius, width = (float(v) for v in boundary_gate)
            if not (math.isfinite(radius) and radius >= 0 and math.isfinite(width) and width > 0):
                raise InvalidInputError(
                    f"boundary_gate must be (radius >= 0, width > 0) in metres and units of "
                    f"σ(t), got {boundary_gate!r}"
                )
            self.boundary_gate = (radius, width)
        # The picture shows the goal to the target network only, so the support network's
        # picture is a function of the boxes alone: cached and deduplicated on them.
        self._condition_start = 2 if kind == "target" else 4
        c1, c2, c3 = CONV_CHANNELS
        c0 = IMAGE_CHANNELS + (2 if self.coordinates else 0)
        self.conv1 = nn.Conv2d(c0, c1, 5, stride=2, padding=2)  # 64 -> 32, field 5 px
        self.conv2 = nn.Conv2d(c1, c2, 5, stride=2, padding=2)  # 32 -> 16, field 13 px
        self.conv3 = nn.Conv2d(c2, c3, 3, stride=2, padding=1)  # 16 -> 8, field 21 px
        side = IMAGE_SIZE // 8
        self.image_vector = nn.Linear(c3 * side * side, hidden_dim)
        self.time_embed = nn.Sequential(
            GaussianFourierProjection(fourier_dim, fourier_scale),
            nn.Linear(fourier_dim, hidden_dim),
            nn.SiLU(),
        )
        self.agent_embed = nn.Sequential(nn.Linear(2, hidden_dim), nn.SiLU())
        local = c1 + c2 + c3 if self.local_features else 0
        width = 3 * hidden_dim + local
        if fusion == "mlp":
            self.head = nn.Sequential(
                nn.Linear(width, hidden_dim),
                nn.SiLU(),
                nn.Linear(hidden_dim, hidden_dim),
                nn.SiLU(),
                nn.Linear(hidden_dim, 2),
            )
        else:
            self.head = nn.Sequential(nn.Linear(width, 2))
        grid = torch.linspace(-1.0 + 1.0 / IMAGE_SIZE, 1.0 - 1.0 / IMAGE_SIZE, IMAGE_SIZE)
        ys, xs = torch.meshgrid(-grid, grid, indexing="ij")  # row 0 is the top (+y)
        self.register_buffer("coordinate_channels", torch.stack([xs, ys])[None], persistent=False)
        # From normalised agent units to grid_sample's [-1, 1] across the picture.
        self._to_grid = self.position_scale / VIEW_HALF_EXTENT
        self._cache: tuple[Tensor, tuple[Tensor, ...]] | None = None
        # The maps' sides (32, 16, 8), first rows in the table and real channels (the table
        # pads each map to the widest).
        sides = [IMAGE_SIZE // 2, IMAGE_SIZE // 4, IMAGE_SIZE // 8]
        self.register_buffer(
            "_map_sizes", torch.tensor(sides, dtype=torch.float32), persistent=False
        )
        starts = np.cumsum([0] + [s * s for s in sides[:-1]])
        self.register_buffer(
            "_map_offsets", torch.tensor(starts, dtype=torch.long), persistent=False
        )
        columns = [
            k * max(CONV_CHANNELS) + c for k, n in enumerate(CONV_CHANNELS) for c in range(n)
        ]
        self.register_buffer("_local_columns", torch.tensor(columns), persistent=False)

    def options(self) -> dict[str, Any]:
        """Every keyword argument of the constructor, resolved (a field file records them)."""
        return {
            "hidden_dim": self.hidden_dim,
            "fourier_dim": self.fourier_dim,
            "fourier_scale": self.fourier_scale,
            "sigma": self.sigma,
            "position_scale": self.position_scale,
            "local_features": self.local_features,
            "fusion": self.fusion,
            "coordinates": self.coordinates,
            "boundary_gate": None if self.boundary_gate is None else list(self.boundary_gate),
        }

    # -- the picture's encoding ------------------------------------------------------
    def encode(self, images: Tensor) -> tuple[Tensor, ...]:
        """Pictures ``[U, 64, 64, 3]`` float in [0, 1] -> ``(image vector [U, H], maps,
        clearance)``: what the head reads, per scene; ``maps`` [U, R, C] holds the three
        convolution maps' pixels as rows (channels last, padded to the widest), so that
        reading them at an agent is a row lookup; ``clearance`` [U, 64²] the picture's
        clearance map in metres (:func:`picture_clearances`), for the gate (empty without)."""
        x = images.permute(0, 3, 1, 2)
        if self.coordinates:
            x = torch.cat([x, self.coordinate_channels.expand(x.shape[0], -1, -1, -1)], dim=1)
        m1 = F.silu(self.conv1(x))
        m2 = F.silu(self.conv2(m1))
        m3 = F.silu(self.conv3(m2))
        vector = self.image_vector(m3.flatten(1))
        table = images.new_zeros(images.shape[0], 0, 1)
        if self.local_features:
            # One table of the three maps, channels last and padded to the widest: [U, R, C].
            width = max(CONV_CHANNELS)
            table = torch.cat(
                [
                    F.pad(m.permute(0, 2, 3, 1), (0, width - m.shape[1])).flatten(1, 2)
                    for m in (m1, m2, m3)
                ],
                dim=1,
            )
        clearance = images.new_zeros(images.shape[0], 0)
        if self.boundary_gate is not None:
            pixels = (images.detach() * 255.0).round().to(torch.uint8).numpy()
            clearance = torch.from_numpy(picture_clearances(pixels)).flatten(1)
        return (vector, table, clearance)

    def _encode_states(self, conditions: Tensor) -> tuple[Tensor, ...]:
        """Encodings of the scenes of ``conditions`` [U, d − c] (the state after the agent
        and, for the support network, the goal)."""
        states = torch.zeros(conditions.shape[0], self.dim)
        states[:, self._condition_start :] = conditions
        pictures = state_images(states.numpy(), goal=self.kind == "target")
        return self.encode(torch.from_numpy(pictures).to(torch.float32) / 255.0)

    def _encodings(self, states: Tensor) -> tuple[tuple[Tensor, ...], Tensor]:
        """``(encodings, scene)``: the encodings of the batch's distinct scenes and each row's
        scene index into them; each distinct scene encoded once. Under
        ``torch.inference_mode`` the last call's encodings (one per row) are reused where a
        row's scene did not change."""
        conditions = states[:, self._condition_start :].detach()
        if not torch.is_inference_mode_enabled():
            distinct, inverse = torch.unique(conditions, dim=0, return_inverse=True)
            return self._encode_states(distinct), inverse
        rows = torch.arange(conditions.shape[0])
        cached = self._cache
        if cached is not None and cached[0].shape == conditions.shape:
            changed = (cached[0] != conditions).any(dim=1)
            if not bool(changed.any()):
                return cached[1], rows
            which = changed.nonzero()[:, 0]
            encodings = tuple(c.clone() for c in cached[1])
            for old, new in zip(encodings, self._encode_states(conditions[which]), strict=True):
                old[which] = new
        else:
            encodings = self._encode_states(conditions)
        self._cache = (conditions.clone(), encodings)
        return encodings, rows

    def train(self, mode: bool = True) -> ImageScoreNet:
        self._cache = None
        return super().train(mode)

    def load_state_dict(self, *args: Any, **kwargs: Any) -> Any:
        self._cache = None
        return super().load_state_dict(*args, **kwargs)

    # -- the head ----------------------------------------------------------------------
    def _grid(self, agent: Tensor) -> Tensor:
        """Agent positions [B, 2] (normalised) as ``grid_sample``'s coordinates (x right,
        y down, ``[-1, 1]`` across the picture)."""
        return torch.stack([agent[:, 0], -agent[:, 1]], dim=1) * self._to_grid

    def _local(self, table: Tensor, scene: Tensor, agent: Tensor) -> Tensor:
        """The three maps read bilinearly at the agents [B, 2] (``grid_sample``'s
        ``align_corners=False`` with border padding, for each map), row ``i`` in scene
        ``scene[i]`` of ``table`` (:meth:`encode`): [B, C1 + C2 + C3], without copying a
        map per row and in one gather for the three."""
        sampled = _bilinear(table, scene, self._grid(agent), self._map_sizes, self._map_offsets)
        return sampled.flatten(1)[:, self._local_columns]

    def head_scores(
        self, encodings: tuple[Tensor, ...], scene: Tensor, agent: Tensor, t: Tensor
    ) -> Tensor:
        """The score ``[B, 2]`` at normalised agent positions ``agent`` [B, 2] and noise
        levels ``t`` [B], row ``i`` in the scene ``encodings[·][scene[i]]``."""
        vector = encodings[0]
        parts = [vector[scene], self.agent_embed(agent), self.time_embed(t)]
        if self.local_features:
            parts.append(self._local(encodings[1], scene, agent))
        out = self.head(torch.cat(parts, dim=1))
        std = marginal_std_tensor(t, self.sigma)[:, None]
        if self.boundary_gate is not None:
            out = out * self._gate(encodings[2], scene, agent, std)
        return out / (std + STD_EPS)

    def _gate(self, clearance: Tensor, scene: Tensor, agent: Tensor, std: Tensor) -> Tensor:
        """``exp(−(u/c)²/2)`` [B, 1], ``u = max(d − r, 0) / σ(t)``: ``d`` the picture's
        clearance at the agent (metres, read bilinearly), ``r`` the agent's radius, ``c`` the
        width, σ(t) in metres (the gate of ``navigation-gated-mlp``, its distances read off
        the picture)."""
        radius, width = self.boundary_gate  # type: ignore[misc]
        side = torch.full((1,), float(IMAGE_SIZE))
        offset = torch.zeros(1, dtype=torch.long)
        table = clearance.reshape(clearance.shape[0], -1, 1)
        d = _bilinear(table, scene, self._grid(agent).detach(), side, offset)[:, 0, 0]
        u = (d - radius).clamp(min=0.0)[:, None] / (std * self.position_scale * width)
        return torch.exp(-0.5 * u * u)

    def forward(self, states: Tensor, t: Tensor) -> Tensor:
        """``states`` [B, d], ``t`` [B] -> score of the agent part [B, 2]; each state's
        picture drawn from its condition."""
        if states.ndim != 2 or states.shape[1] != self.dim:
            raise ShapeError(f"states must have shape (B, {self.dim}), got {tuple(states.shape)}")
        encodings, scene = self._encodings(states)
        return self.head_scores(encodings, scene, states[:, :2], t)

    def score_images(self, images: np.ndarray, agents: np.ndarray, t: float) -> np.ndarray:
        """The score at agents ``(B, 2)`` (normalised, float32) in the scenes of pictures
        ``(B, 64, 64, 3)`` (uint8, or float32 in [0, 1]; checked), at noise level ``t``."""
        if not (isinstance(agents, np.ndarray) and agents.dtype == np.float32):
            raise InvalidInputError("agents must be a float32 numpy array of shape (B, 2)")
        if agents.ndim != 2 or agents.shape[1] != 2:
            raise ShapeError(f"agents must have shape (B, 2), got {agents.shape}")
        if not np.isfinite(agents).all():
            raise InvalidInputError("agents contain a non-finite value")
        pixels = check_images(images, batch=agents.shape[0])
        with torch.inference_mode():
            encodings = self.encode(torch.from_numpy(pixels))
            t_vec = torch.full((agents.shape[0],), float(t))
            scene = torch.arange(agents.shape[0])
            return self.head_scores(encodings, scene, torch.from_numpy(agents), t_vec).numpy()


def _bilinear(table: Tensor, scene: Tensor, grid: Tensor, sizes: Tensor, offsets: Tensor) -> Tensor:
    """Square maps of sides ``sizes`` [M] stored as rows of ``table`` [U, R, C] (map ``k``
    from row ``offsets[k]``, row-major) read bilinearly at ``grid`` [B, 2] (``grid_sample``'s
    ``align_corners=False`` with border padding) in scene ``scene`` [B]: [B, M, C]."""
    x = torch.minimum(((grid[:, :1] + 1.0) * sizes - 1.0).mul(0.5).clamp(min=0.0), sizes - 1.0)
    y = torch.minimum(((grid[:, 1:] + 1.0) * sizes - 1.0).mul(0.5).clamp(min=0.0), sizes - 1.0)
    x0 = torch.minimum(x.detach().floor(), sizes - 2.0)
    y0 = torch.minimum(y.detach().floor(), sizes - 2.0)
    wx, wy = (x - x0)[..., None], (y - y0)[..., None]  # [B, M, 1]
    width = sizes.long()
    base = scene[:, None] * table.shape[1] + offsets + y0.long() * width + x0.long()
    corners = torch.stack([base, base + 1, base + width, base + width + 1], dim=2)
    rows = table.reshape(-1, table.shape[2])[corners]  # [B, M, 4, C]
    weights = torch.stack([(1 - wx) * (1 - wy), wx * (1 - wy), (1 - wx) * wy, wx * wy], dim=2)
    return (rows * weights).sum(dim=2)


def _build(layout: str | StateLayout, kind: str, options: dict[str, Any]) -> ImageScoreNet:
    from dualgf.tasks import get_task

    options.setdefault("position_scale", get_task("navigation-static").config["position_scale"])
    return ImageScoreNet(layout, kind, **options)


@register_network("navigation-image")
def _navigation_image(layout: str | StateLayout, kind: str, **options: Any) -> nn.Module:
    return _build(layout, kind, options)


@register_network("navigation-image-gated")
def _navigation_image_gated(layout: str | StateLayout, kind: str, **options: Any) -> nn.Module:
    from dualgf.tasks import get_task

    from .networks import NAVIGATION_GATE_WIDTH

    options.setdefault(
        "boundary_gate",
        (get_task("navigation-static").config["agent_radius"], NAVIGATION_GATE_WIDTH),
    )
    return _build(layout, kind, options)


@register_network("navigation-image-d4")
def _navigation_image_d4(layout: str | StateLayout, kind: str, **options: Any) -> nn.Module:
    options.setdefault("local_features", False)
    options.setdefault("fusion", "linear")
    options.setdefault("coordinates", False)
    return _build(layout, kind, options)
