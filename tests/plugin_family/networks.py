"""The rail family's score network, registered by name (``dualgf.fields.NETWORKS``)."""

from __future__ import annotations

from torch import nn

from dualgf.fields import register_network
from dualgf.layout import StateLayout


@register_network("rail-mlp")
def rail_mlp(layout: str | StateLayout, kind: str, hidden: int = 16) -> nn.Module:
    """A small MLP over the whole state (the time input left out: a test network)."""
    if isinstance(layout, str):
        layout = StateLayout.parse(layout)
    return nn.Sequential(nn.Linear(layout.dim, hidden), nn.Tanh(), nn.Linear(hidden, 1))
