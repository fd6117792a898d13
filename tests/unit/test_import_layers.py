"""Imports flow one way: no module of pfdem imports, even lazily or for typing, one that
imports it back (the registry and the result type sit below their users)."""

from __future__ import annotations

import ast
from pathlib import Path

import pfdem

SRC = Path(pfdem.__file__).parent

# The package root's lazy ``pfdem.run`` facade is the one allowed upward import.
FACADE = "pfdem"
# campaigns/engine ↔ analyze ↔ figures is being broken on its owner's branch; drop this
# exemption once that lands.
PENDING = ("pfdem.campaigns.",)


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imported(path: Path, name: str, known: set[str]) -> set[str]:
    """Every pfdem module ``path`` imports: top level, in functions and under TYPE_CHECKING."""
    found: set[str] = set()
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join([*base, *([node.module] if node.module else [])])
            else:
                module = node.module or ""
            found.add(module)
            found.update(f"{module}.{alias.name}" for alias in node.names)
    resolved = set()
    for target in found:
        while target and target not in known:
            target = target.rpartition(".")[0]
        if target and target != name:
            resolved.add(target)
    return resolved


def _import_graph() -> dict[str, set[str]]:
    paths = {_module_name(p): p for p in SRC.rglob("*.py")}
    known = set(paths)
    return {name: _imported(path, name, known) - {FACADE} for name, path in paths.items()}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    components: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        for nxt in graph[node]:
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    for node in graph:
        if node not in index:
            visit(node)
    return components


def test_cycle_finder_sees_a_cycle() -> None:
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_cycles() -> None:
    cycles = [c for c in _cycles(_import_graph()) if not all(m.startswith(PENDING) for m in c)]
    assert cycles == []


def test_registry_and_result_sit_below_their_users() -> None:
    graph = _import_graph()
    assert not any(m.startswith("pfdem.scenarios") for m in graph["pfdem.config.registry"])
    assert "pfdem.api" not in graph["pfdem.driver.runner"]
    assert "pfdem.config.registry" in graph["pfdem.scenarios"]
