"""The import graph of the project's packages: no cycle, and the layers import one way.

Every ``import`` statement counts, also those inside functions (an import hidden in a function
still ties the two modules together). The graph is read from the sources with ``ast``, so the
test sees exactly what is committed.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

from fmu_support import ROOT

PACKAGES = ("omnimav_fmu", "fmu_src", "harness")

#: The layers, lowest first, and what each may import besides itself (a layer, or one module): the
#: library knows neither FMI nor the master; the generic co-simulation master knows nothing of the
#: vehicle (it compiles its C loop with the kernels' compiler into their cache, nothing else).
LAYERS: dict[str, set[str]] = {
    "omnimav_fmu": set(),
    "fmu_src.pythonfmu": {"omnimav_fmu"},
    "fmu_src.build": {"omnimav_fmu", "fmu_src.pythonfmu"},
    "harness.cosim": {"omnimav_fmu.kernels.compiler", "omnimav_fmu.kernels.cache"},
    "harness.systems": {"omnimav_fmu", "harness.cosim"},
    "harness.report": {"omnimav_fmu", "harness.cosim"},
    "harness.robustness": {"omnimav_fmu", "harness.cosim", "harness.systems", "harness.report"},
    "harness.docs": {"omnimav_fmu", "harness.cosim", "harness.systems", "harness.report", "harness.robustness"},
    "harness.commands": {"omnimav_fmu", "harness.cosim", "harness.systems", "harness.report", "harness.robustness",
                         "harness.docs"},
}


def layer_of(module: str) -> str:
    """The layer of a module: the longest key of :data:`LAYERS` it lies in, or the module itself."""
    return max((k for k in LAYERS if module == k or module.startswith(f"{k}.")), key=len, default=module)


def module_name(path: Path) -> str:
    """Dotted module name of a source file under ROOT (a package's ``__init__`` is the package)."""
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def project_modules() -> dict[str, Path]:
    """Every module of the project's packages by dotted name."""
    return {module_name(p): p for package in PACKAGES for p in sorted((ROOT / package).rglob("*.py"))
            if "__pycache__" not in p.parts}


def imported_modules(name: str, path: Path, known: set[str]) -> set[str]:
    """The project modules that module ``name`` imports (absolute and relative, anywhere in it)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            targets = [base] + [f"{base}.{alias.name}" for alias in node.names]
        else:
            continue
        for target in targets:
            while target and target not in known:
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


def import_graph() -> dict[str, set[str]]:
    """Module -> the project modules it imports."""
    modules = project_modules()
    known = set(modules)
    return {name: imported_modules(name, path, known) for name, path in modules.items()}


def find_cycle(graph: dict[str, set[str]]) -> list[str]:
    """One import cycle of ``graph`` as a list of modules (first == last), or [] if there is none.

    A package's ``__init__`` importing its own submodules is not a cycle by itself: the edge
    from a submodule up to its package (``from . import x`` resolving to the package) is dropped.
    """
    edges = {m: {t for t in targets if not m.startswith(f"{t}.")} for m, targets in graph.items()}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str]:
        state[node] = 1
        stack.append(node)
        for target in sorted(edges.get(node, ())):
            if state.get(target) == 1:
                return stack[stack.index(target):] + [target]
            if target not in state:
                cycle = visit(target)
                if cycle:
                    return cycle
        stack.pop()
        state[node] = 2
        return []

    for node in sorted(edges):
        if node not in state:
            cycle = visit(node)
            if cycle:
                return cycle
    return []


def test_the_graph_is_read():
    graph = import_graph()
    assert "omnimav_fmu.kernels.cache" in graph["omnimav_fmu.kernels.compiled"]
    assert "omnimav_fmu.kernels.spec" in graph["omnimav_fmu.kernels.python_source"]


def test_no_import_cycle():
    assert find_cycle(import_graph()) == []


def test_the_cycle_finder_finds_a_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"p": {"p.x"}, "p.x": {"p"}}) == []


def test_every_module_is_in_a_layer():
    assert sorted(m for m in import_graph() if layer_of(m) not in LAYERS and m not in PACKAGES) == []


@pytest.mark.parametrize("layer", LAYERS)
def test_layers_import_one_way(layer):
    allowed = LAYERS[layer] | {layer}
    wrong = sorted((m, t) for m, targets in import_graph().items() if layer_of(m) == layer
                   for t in targets if layer_of(t) not in allowed and t not in allowed and t not in PACKAGES)
    assert wrong == []
