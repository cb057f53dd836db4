"""The type stubs of ``dualgf._core`` agree with the compiled module.

The stubs (``python/dualgf/_core/``, one ``__init__.pyi`` per module: ``_core`` and each
family's submodule) are generated from the bindings' source by ``cargo run --bin stub_gen``
(pyo3-stub-gen), and ``.ci/run`` fails when the committed ones differ from what it writes.
These tests check what generation cannot: every function, class and method the compiled
module defines is declared and nothing else is, each with the parameters PyO3 reports
(``__text_signature__``: names, order, positional or keyword-only, defaults).
"""

from __future__ import annotations

import ast
import importlib
import inspect
import types
from pathlib import Path

import pytest

from dualgf import _core

STUB_ROOT = Path(_core.__file__).with_name("_core")
#: The family submodules of ``_core`` (``src/families/``).
SUBMODULES = sorted(
    name for name, value in vars(_core).items() if isinstance(value, types.ModuleType)
)
MODULES = ["", *SUBMODULES]


def _module(sub: str) -> types.ModuleType:
    return getattr(_core, sub) if sub else _core


def _stub_file(sub: str) -> Path:
    return STUB_ROOT / sub / "__init__.pyi" if sub else STUB_ROOT / "__init__.pyi"


def _stub_tree(sub: str) -> dict[str, ast.FunctionDef | ast.ClassDef]:
    tree = ast.parse(_stub_file(sub).read_text())
    return {
        node.name: node for node in tree.body if isinstance(node, ast.FunctionDef | ast.ClassDef)
    }


def _runtime(sub: str) -> dict[str, object]:
    return {
        name: value
        for name, value in vars(_module(sub)).items()
        if not name.startswith("_") and (callable(value) or isinstance(value, type))
    }


def _stub_params(node: ast.FunctionDef, drop_self: bool) -> list[tuple[str, str, str | None]]:
    """``(name, kind, default)`` per parameter of a stub function."""
    args = node.args
    positional = [*args.posonlyargs, *args.args]
    if drop_self:
        positional = positional[1:]
    defaults = [None] * (len(positional) - len(args.defaults)) + list(args.defaults)
    params = [
        (a.arg, "positional", None if d is None else ast.unparse(d))
        for a, d in zip(positional, defaults, strict=True)
    ]
    params += [
        (a.arg, "keyword", None if d is None else ast.unparse(d))
        for a, d in zip(args.kwonlyargs, args.kw_defaults, strict=True)
    ]
    return params


def _runtime_params(obj: object) -> list[tuple[str, str, str | None]]:
    signature = inspect.signature(obj)
    out = []
    for p in signature.parameters.values():
        if p.name in ("self", "cls"):
            continue
        kind = "keyword" if p.kind is inspect.Parameter.KEYWORD_ONLY else "positional"
        default = None if p.default is inspect.Parameter.empty else repr(p.default)
        out.append((p.name, kind, default))
    return out


def _normalise(params: list[tuple[str, str, str | None]]) -> list[tuple[str, str, str | None]]:
    # The same default may be spelled "uniform" or 'uniform'.
    return [(n, k, None if d is None else d.replace('"', "'")) for n, k, d in params]


def test_the_family_submodules_import_by_name() -> None:
    assert SUBMODULES == ["balls", "navigation", "rooms"]
    for sub in SUBMODULES:
        assert importlib.import_module(f"dualgf._core.{sub}") is getattr(_core, sub)
        assert _stub_file(sub).is_file()


@pytest.mark.parametrize("sub", MODULES)
def test_every_binding_has_a_stub_and_every_stub_a_binding(sub: str) -> None:
    stubs, runtime = set(_stub_tree(sub)), set(_runtime(sub))
    assert runtime - stubs == set(), "not declared in the stubs"
    assert stubs - runtime == set(), "declared in the stubs, not in the module"


BINDINGS = [(sub, name) for sub in MODULES for name in sorted(_runtime(sub))]


@pytest.mark.parametrize(("sub", "name"), BINDINGS)
def test_the_stub_has_the_bindings_parameters(sub: str, name: str) -> None:
    node, obj = _stub_tree(sub)[name], _runtime(sub)[name]
    if isinstance(node, ast.FunctionDef):
        assert _normalise(_stub_params(node, drop_self=False)) == _normalise(_runtime_params(obj))
        return
    methods = {m.name: m for m in node.body if isinstance(m, ast.FunctionDef)}
    assert "__init__" in methods or "__new__" in methods, f"{name} has no constructor stub"
    constructor = methods.get("__init__") or methods["__new__"]
    assert _normalise(_stub_params(constructor, drop_self=True)) == _normalise(
        _runtime_params(obj)
    ), f"{name}'s constructor"
    assert isinstance(obj, type)
    for attribute, value in vars(obj).items():
        if not attribute.startswith("_") and inspect.isdatadescriptor(value):
            assert attribute in methods, f"property {name}.{attribute} is not declared"
    for method_name, method in vars(obj).items():
        # Slots such as __call__ report no signature of their own ((*args, **kwargs)).
        if method_name.startswith("_"):
            continue
        if not callable(method) or getattr(method, "__text_signature__", None) is None:
            continue
        assert method_name in methods, f"{name}.{method_name} is not declared"
        bound = getattr(obj, method_name)
        assert _normalise(_stub_params(methods[method_name], drop_self=True)) == _normalise(
            _runtime_params(bound)
        ), f"{name}.{method_name}"
