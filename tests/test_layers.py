"""The package's layers: a module imports only from its own layer or below, and no import loops.

The layers, lowest first, as README.md "What the pieces are" shows them. Imports are read from the
source (top-level and function-level alike), so a lazy import cannot hide an upward one.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

from helpers import ROOT

PKG = ROOT / "python" / "tubedem"
LAYERS = [
    {"tubedem", "tubedem.errors", "tubedem.geometry", "tubedem.slabs", "tubedem.timestep", "tubedem.io"},
    {"tubedem.theory", "tubedem.packing"},
    {"tubedem.scene", "tubedem.scenetext"},
    {"tubedem.engines", "tubedem.analysis"},
    {"tubedem.run"},
    {"tubedem.study"},
    {"tubedem.cli", "tubedem.api"},
]


def _module(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _layer(module: str) -> int:
    for depth in (2, 1):
        head = ".".join(module.split(".")[:depth])
        for k, names in enumerate(LAYERS):
            if head in names:
                return k
    raise AssertionError(f"module {module} is in no layer: add it to LAYERS and to the README")


def _imports(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0 and node.module.startswith("tubedem"):
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names
                       if (PKG.parent / node.module.replace(".", "/") / f"{a.name}.py").exists())
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("tubedem"))
    return out


MODULES = {_module(p): p for p in sorted(PKG.rglob("*.py"))}


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_import_from_a_higher_layer(module):
    if module == "tubedem":                      # the package exports the API lazily, on first use
        return
    mine = _layer(module)
    up = sorted(m for m in _imports(MODULES[module]) if m != "tubedem" and _layer(m) > mine)
    assert not up, f"{module} (layer {mine}) imports from a higher layer: {up}"


def test_no_relative_imports_and_no_loops():
    graph = {}
    for module, path in MODULES.items():
        tree = ast.parse(path.read_text())
        assert not any(isinstance(n, ast.ImportFrom) and n.level for n in ast.walk(tree)), module
        graph[module] = {m for m in _imports(path) if m in MODULES and m != module}
    state: dict[str, int] = {}

    def visit(m, stack):
        state[m] = 1
        for n in graph[m]:
            if state.get(n) == 1:
                raise AssertionError("import loop: " + " -> ".join(stack[stack.index(n):] + [n]))
            if n not in state:
                visit(n, stack + [n])
        state[m] = 2

    for m in graph:
        if m not in state:
            visit(m, [m])


def test_no_module_over_500_lines():
    long = {m: n for m, p in MODULES.items() if (n := len(p.read_text().splitlines())) > 500}
    assert not long, long
