"""The type stubs of ``dualgf._core`` agree with the compiled module.

Every function, class and method the bindings define is declared in ``_core.pyi`` and
nothing else is, each with the parameters PyO3 reports (``__text_signature__``: names,
order, positional or keyword-only, defaults), so the stubs cannot drift from the Rust
source unnoticed.
"""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import pytest

from dualgf import _core

STUBS = Path(_core.__file__).with_name("_core.pyi")
#: Names the stub file defines for its own annotations.
STUB_ALIASES = {"F32", "Field", "Layout"}


def _stub_tree() -> dict[str, ast.FunctionDef | ast.ClassDef]:
    tree = ast.parse(STUBS.read_text())
    return {
        node.name: node for node in tree.body if isinstance(node, ast.FunctionDef | ast.ClassDef)
    }


def _runtime() -> dict[str, object]:
    return {
        name: value
        for name, value in vars(_core).items()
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


def test_every_binding_has_a_stub_and_every_stub_a_binding() -> None:
    stubs, runtime = set(_stub_tree()), set(_runtime())
    assert runtime - stubs == set(), "not declared in _core.pyi"
    assert stubs - runtime - STUB_ALIASES == set(), "declared in _core.pyi, not in the module"


@pytest.mark.parametrize("name", sorted(_runtime()))
def test_the_stub_has_the_bindings_parameters(name: str) -> None:
    node, obj = _stub_tree()[name], _runtime()[name]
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
