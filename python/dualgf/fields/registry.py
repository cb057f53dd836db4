"""Score networks found by name (the pattern of score_sde's model registry).

A field file and a training run record the network's name; a family names its network
(``TaskFamily.network``). The networks live in their families' folders
(``TaskFamily.network_modules``), imported the first time the registry is read, so that
this layer imports no family. Each builder takes ``(layout, kind, **options)``::

    from dualgf.fields import build_network
    net = build_network("navigation-mlp", "*agent:2,goal:2,obstacle0:5,...", "target")
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from importlib import import_module
from typing import Any

from torch import nn

from dualgf.errors import InvalidInputError
from dualgf.layout import StateLayout

__all__ = ["NETWORKS", "build_network", "register_network"]

_BUILDERS: dict[str, Callable[..., nn.Module]] = {}
#: The families whose network modules are imported (a family registered later is loaded
#: when the registry is next read).
_LOADED: set[str] = set()


def _load_family_networks() -> None:
    """Imports the network modules of every registered family not loaded yet (each module
    registers its builders with :func:`register_network`)."""
    from dualgf.registry import ENTRY_POINTS, get_family

    for name in [n for n in ENTRY_POINTS if n not in _LOADED]:
        for module in get_family(name).network_modules:
            import_module(module)
        _LOADED.add(name)


class _Networks(Mapping[str, Callable[..., nn.Module]]):
    """``name -> builder``: the builders registered, every family's loaded first."""

    def __getitem__(self, name: str) -> Callable[..., nn.Module]:
        _load_family_networks()
        return _BUILDERS[name]

    def __iter__(self) -> Iterator[str]:
        _load_family_networks()
        return iter(dict(_BUILDERS))

    def __len__(self) -> int:
        _load_family_networks()
        return len(_BUILDERS)

    def __contains__(self, name: object) -> bool:
        _load_family_networks()
        return name in _BUILDERS


#: ``name -> builder(layout, kind, **options)`` (read-only; add with
#: :func:`register_network`).
NETWORKS: Mapping[str, Callable[..., nn.Module]] = _Networks()


def register_network(name: str) -> Callable[[Callable[..., nn.Module]], Callable[..., nn.Module]]:
    """Registers a builder under ``name`` (a decorator)."""

    def register(builder: Callable[..., nn.Module]) -> Callable[..., nn.Module]:
        if name in _BUILDERS:
            raise InvalidInputError(f"a network called {name!r} is registered already")
        _BUILDERS[name] = builder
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
