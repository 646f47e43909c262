"""The layers of ``vpcframe/``, bottom first, and the import graph drawn from the source.

A module may import modules of its own layer and of the layers below it, never one above
(``tests/core/test_import_layers.py``; imports inside functions and under ``TYPE_CHECKING``
count). A module belongs to the layer of the longest prefix of its dotted name listed in
:data:`LAYERS`. The graph is read with :mod:`ast` only: nothing is imported.
"""

from __future__ import annotations

import ast
from pathlib import Path

#: Bottom first. Each layer: (name, the modules or packages it holds).
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    # Shared types and rules, and the public names of what a run records (read by everyone).
    ("foundation", ("vpcframe", "vpcframe.types", "vpcframe.validation", "vpcframe.geometry",
                    "vpcframe.storage", "vpcframe.cached_folder", "vpcframe.tracking.names",
                    # masking secrets in anything written or printed (standard library only)
                    "vpcframe.tracking.redact")),
    ("plugin contracts", ("vpcframe.plugins",)),
    # What the method computes; plugins and the built-ins' helpers.
    ("domain", ("vpcframe.groundtruth", "vpcframe.strategies", "vpcframe.metrics",
                "vpcframe.extractors", "vpcframe.data", "vpcframe.features", "vpcframe.plots")),
    ("plugin authors' API", ("vpcframe.api", "vpcframe.scaffold")),
    ("config", ("vpcframe.config",)),
    # Contract checks that compose a config (check_entry_point).
    ("plugin authors' kit", ("vpcframe.testing",)),
    # What a run is called (params, tags, labels): pure functions of the resolved config.
    ("run labels", ("vpcframe.tracking.params", "vpcframe.tracking.sweep_labels")),
    ("training", ("vpcframe.training",)),
    ("stages", ("vpcframe.stages", "vpcframe.discovery")),
    # Reads a store back through the public names (vpcframe-report, a sweep's report).
    ("report", ("vpcframe.report",)),
    # The run's model, predictions and their reuse (vpcframe-predict, --recompute), beside the
    # recorder that writes them.
    ("tracking", ("vpcframe.tracking", "vpcframe.serving")),
    ("pipeline", ("vpcframe.pipeline",)),
    ("app", ("vpcframe.cli", "vpcframe.devtools")),
)

#: Edges owned by another change in flight, tolerated until it lands (importer, imported).
#: The integrator removes each line once its owner's branch is merged.
PENDING_EDGES: tuple[tuple[str, str], ...] = (
)


def module_names(package_dir: Path) -> dict[str, Path]:
    """Dotted name -> file of every module under ``package_dir`` (a package's is its
    ``__init__.py``)."""
    out = {}
    for path in sorted(package_dir.rglob("*.py")):
        parts = list(path.relative_to(package_dir.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def imports_of(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The modules of ``modules`` that ``name`` (file ``path``) imports, anywhere in the file.
    ``from package import module`` is an import of that module, else of the package."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                head = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*head, *([node.module] if node.module else [])])
            for alias in node.names:
                found.add(f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base)
    return {m for m in found if m in modules and m != name}


def import_graph(package_dir: Path) -> dict[str, set[str]]:
    """importer -> imported, over the modules of ``package_dir``."""
    modules = module_names(package_dir)
    return {name: imports_of(name, path, modules) for name, path in modules.items()}


def layer_of(module: str) -> int:
    """Index in :data:`LAYERS` of the longest listed prefix of ``module``."""
    best, depth = -1, -1
    for index, (_, members) in enumerate(LAYERS):
        for member in members:
            inside = module == member or (member != "vpcframe" and module.startswith(member + "."))
            if inside and len(member) > depth:
                best, depth = index, len(member)
    if best < 0:
        raise KeyError(f"module {module} is in no layer of vpcframe/devtools/layers.py")
    return best


def upward_imports(graph: dict[str, set[str]]) -> list[tuple[str, str]]:
    """Edges from a module to one of a higher layer."""
    return sorted((a, b) for a, targets in graph.items() for b in targets
                  if layer_of(b) > layer_of(a))


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in sorted(graph.get(node, ())):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                top = stack.pop()
                on_stack.discard(top)
                component.append(top)
                if top == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return sorted(found)
