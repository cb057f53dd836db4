"""A family added as a plug-in, as ``docs/guides/adding-a-family.md`` says: the test-only
``rail`` family's Python slice (``tests/plugin_family/``) is registered by one line and
found through every registry without editing the package.

Its Rust slice is ``crates/dualgf-core/tests/toy_family.rs``. The compiled module does not
hold that family (it would be its one line of ``family_table!``), so the core's task list
is extended here to stand in for it; everything else is the package's own code.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from dualgf import _core, registry
from dualgf.errors import InvalidInputError, UnknownTaskError
from dualgf.fields import NETWORKS, build_network
from dualgf.fields import registry as networks

PLUGIN = Path(__file__).with_name("plugin_family")


class _CoreWithRail:
    """The compiled module with the rail family's line added to its table."""

    def tasks(self) -> list[tuple[str, str]]:
        return [*_core.tasks(), ("rail", "rail-reach")]


@pytest.fixture
def rail_core(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """The registries as they are, restored after the test (and the plug-in unloaded)."""
    monkeypatch.setattr(registry, "_core", _CoreWithRail())
    monkeypatch.setattr(registry, "ENTRY_POINTS", dict(registry.ENTRY_POINTS))
    monkeypatch.setattr(registry, "_LOADED", dict(registry._LOADED))
    monkeypatch.setattr(networks, "_BUILDERS", dict(networks._BUILDERS))
    monkeypatch.setattr(networks, "_LOADED", set(networks._LOADED))
    yield
    for name in [m for m in sys.modules if m.split(".")[0] == "plugin_family"]:
        del sys.modules[name]


def test_one_line_registers_the_family_and_it_loads_when_first_asked_for(rail_core: None) -> None:
    assert "plugin_family" not in sys.modules
    registry.register_family("rail", "plugin_family:RAIL")
    assert "plugin_family" not in sys.modules, "registering must not import the plug-in"
    assert list(registry.FAMILIES) == ["navigation", "balls", "rooms", "rail"]
    family = registry.get_family("rail")
    assert family.name == "rail" and family.planners == ("dualgf",)
    assert registry.FAMILIES["rail"] is family
    assert "plugin_family" in sys.modules


def test_its_network_joins_the_registry_even_after_the_registry_was_read(
    rail_core: None,
) -> None:
    assert "navigation-mlp" in NETWORKS  # the registry read before the family exists
    assert "rail-mlp" not in NETWORKS
    registry.register_family("rail", "plugin_family:RAIL")
    assert "rail-mlp" in NETWORKS
    net = build_network("rail-mlp", "*disc:1,goal:1", "target")
    assert sum(p.numel() for p in net.parameters()) == 2 * 16 + 16 + 16 + 1


def test_registration_is_checked(rail_core: None) -> None:
    with pytest.raises(InvalidInputError, match="registered already"):
        registry.register_family("balls", "plugin_family:RAIL")
    with pytest.raises(InvalidInputError, match="the core has no family 'kitchens'"):
        registry.register_family("kitchens", "plugin_family:RAIL")
    with pytest.raises(InvalidInputError, match="module:attribute"):
        registry.register_family("rail", "plugin_family.RAIL")
    with pytest.raises(UnknownTaskError, match="known families: navigation, balls, rooms"):
        registry.get_family("rail")


def test_the_slice_imports_only_the_families_layer_and_below() -> None:
    """The plug-in's modules obey the rule the package's own families do
    (``tests/test_layers.py``), read the same way from their source."""
    import test_layers

    known = set(test_layers._modules())
    families_layer = [name for name, _ in test_layers.LAYERS].index("families")
    for path in sorted(PLUGIN.glob("*.py")):
        imported = test_layers._imports(f"dualgf.families.rail.{path.stem}", path, known)
        above = sorted(m for m in imported if test_layers._layer(m) > families_layer)
        assert not above, f"{path.name} imports {above}"
