"""Score networks found by name (the pattern of score_sde's model registry).

A field file and a training run record the network's name; a family names its network
(``TaskFamily.network``). Each builder takes ``(layout, kind, **options)``::

    from dualgf.fields import build_network
    net = build_network("navigation-mlp", "*agent:2,goal:2,obstacle0:5,...", "target")
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from torch import nn

from dualgf.errors import InvalidInputError
from dualgf.layout import StateLayout

__all__ = ["NETWORKS", "build_network", "register_network"]

#: ``name -> builder(layout, kind, **options)``.
NETWORKS: dict[str, Callable[..., nn.Module]] = {}


def register_network(name: str) -> Callable[[Callable[..., nn.Module]], Callable[..., nn.Module]]:
    """Registers a builder under ``name`` (a decorator)."""

    def register(builder: Callable[..., nn.Module]) -> Callable[..., nn.Module]:
        if name in NETWORKS:
            raise InvalidInputError(f"a network called {name!r} is registered already")
        NETWORKS[name] = builder
        return builder

    return register


def build_network(name: str, layout: str | StateLayout, kind: str, **options: Any) -> nn.Module:
    """The network ``name`` for states of ``layout`` and field ``kind``."""
    try:
        builder = NETWORKS[name]
    except KeyError:
        raise InvalidInputError(
            f"unknown score network {name!r}; known: {', '.join(sorted(NETWORKS))}"
        ) from None
    network = builder(layout, kind, **options)
    # The name a field file records (with ``network.options()``, the resolved arguments).
    network.network_name = name
    return network
