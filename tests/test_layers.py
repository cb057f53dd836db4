"""The Python package's layers point down (docs/architecture.md).

Every import of a dualgf module, at module level or inside a function, is read from the
source; a module may import its own layer or a lower one, never a higher one, and the
imports of the whole package form no circle (a function-level import that dodges a circle
is a circle). A family plug-in is reached from below only through its registry's string
entry points (``dualgf.families``), as Gymnasium's environments are.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "python" / "dualgf"

#: Layers from the bottom up; a module is in the layer of its longest listed prefix (``*``
#: matches one name: every family's slice follows the same rule, so a new family adds none).
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    (
        "base",
        (
            "dualgf._core",
            "dualgf._files",
            "dualgf._validation",
            "dualgf.analytic",
            "dualgf.errors",
            "dualgf.layout",
            "dualgf.registry",
            "dualgf.tasks",
            "dualgf.threads",
        ),
    ),
    (
        "engine",
        (
            "dualgf.examples",
            "dualgf.fields",
            "dualgf.planners",
            "dualgf.plotting",
            "dualgf.results",
            "dualgf.shipped",
        ),
    ),
    ("families", ("dualgf.families", "dualgf.scenes")),
    (
        "orchestration",
        (
            "dualgf.envs",
            # A family's policy features need Stable-Baselines3 (dualgf.learned).
            "dualgf.families.*.features",
            "dualgf.learned",
            "dualgf.planning",
            "dualgf.runners",
        ),
    ),
    (
        "application",
        (
            "dualgf.demo",
            "dualgf.evaluation",
            # A family's pictures plan: its slice reaches into this layer.
            "dualgf.families.*.figures",
            "dualgf.field_quality",
            "dualgf.figures",
            # Sweeps train and evaluate.
            "dualgf.sweeps",
        ),
    ),
    ("interface", ("dualgf", "dualgf.__main__", "dualgf.cli")),
)


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _matches(module: str, prefix: str) -> bool:
    parts, wanted = module.split("."), prefix.split(".")
    return len(parts) >= len(wanted) and all(
        w in ("*", p) for w, p in zip(wanted, parts, strict=False)
    )


def _layer(module: str) -> int:
    best, level = -1, None
    for index, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            if _matches(module, prefix) and len(prefix) > best:
                best, level = len(prefix), index
    assert level is not None, f"{module} is in no layer: add it to LAYERS"
    return level


def _modules() -> dict[str, Path]:
    found = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
    found["dualgf._core"] = PACKAGE / "_core" / "__init__.pyi"
    return found


def _imports(module: str, path: Path, known: set[str]) -> set[str]:
    """The dualgf modules ``module`` imports anywhere in its source (``TYPE_CHECKING``
    blocks left out: they are never run)."""
    if path.suffix == ".pyi":
        return set()
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: set[str] = set()

    def resolve(name: str) -> str:
        # `from dualgf import _core` imports the submodule, not the package facade.
        while name not in known and "." in name:
            name = name.rpartition(".")[0]
        return name

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                continue
            if isinstance(child, ast.Import):
                found.update(resolve(a.name) for a in child.names if a.name.startswith("dualgf"))
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    base = package.split(".")[: len(package.split(".")) - (child.level - 1)]
                    name = ".".join([*base, child.module] if child.module else base)
                else:
                    name = child.module or ""
                if name.startswith("dualgf"):
                    for alias in child.names:
                        found.add(resolve(f"{name}.{alias.name}"))
            visit(child)

    visit(ast.parse(path.read_text()))
    # Importing a.b.c from outside package a.b runs a.b first (the root package's facade
    # aside: it only gathers names for users; inside a.b, a.b is already being run).
    for name in list(found):
        parts = name.split(".")
        for k in range(2, len(parts)):
            parent = ".".join(parts[:k])
            if not module.startswith(parent + ".") and module != parent:
                found.add(parent)
    found.discard(module)
    return found


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    known = set(modules)
    return {m: _imports(m, p, known) for m, p in modules.items()}


def test_every_module_has_a_layer() -> None:
    for module in _modules():
        _layer(module)


@pytest.mark.parametrize("module", sorted(_modules()))
def test_no_module_imports_a_higher_layer(module: str) -> None:
    graph = _graph()
    mine = _layer(module)
    upward = sorted(m for m in graph[module] if _layer(m) > mine)
    names = [LAYERS[_layer(m)][0] for m in upward]
    assert not upward, (
        f"{module} ({LAYERS[mine][0]}) imports {list(zip(upward, names, strict=True))}"
    )


def test_the_imports_form_no_circle() -> None:
    graph = _graph()
    state: dict[str, int] = {}
    path: list[str] = []

    def walk(module: str) -> None:
        state[module] = 1
        path.append(module)
        for other in sorted(graph[module]):
            if state.get(other) == 1:
                circle = [*path[path.index(other) :], other]
                raise AssertionError("import circle: " + " -> ".join(circle))
            if other not in state:
                walk(other)
        path.pop()
        state[module] = 2

    for module in sorted(graph):
        if module not in state:
            walk(module)
