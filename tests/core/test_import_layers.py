"""The import graph of ``vpcframe/`` (drawn with :mod:`ast`, no torch) has no cycle and no import
that runs up the layers declared in ``vpcframe/devtools/layers.py``; imports inside functions
count. The edges of :data:`~vpcframe.devtools.layers.PENDING_EDGES` (owned by changes in flight)
are tolerated until they land."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from vpcframe.devtools import layers

PACKAGE = Path(__file__).resolve().parents[2] / "vpcframe"


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    edges = layers.import_graph(PACKAGE)
    for importer, imported in layers.PENDING_EDGES:
        edges.get(importer, set()).discard(imported)
    return edges


def test_the_graph_is_read_from_the_source(graph):
    # Known edges, top-level and inside a function, must be seen (the reader is not blind).
    assert "vpcframe.plugins.contracts" in graph["vpcframe.pipeline"]
    assert "vpcframe.pipeline" in graph["vpcframe.cli.app"]  # imported inside run_job
    assert all(layers.layer_of(m) >= 0 for m in graph)  # every module is in a layer


def test_no_import_cycle(graph):
    assert layers.cycles(graph) == []


def test_no_import_runs_up_the_layers(graph):
    up = [f"{a} ({layers.LAYERS[layers.layer_of(a)][0]}) -> {b} "
          f"({layers.LAYERS[layers.layer_of(b)][0]})" for a, b in layers.upward_imports(graph)]
    assert not up, "imports that run up the layers of vpcframe/devtools/layers.py:\n" + "\n".join(up)


def test_pending_edges_still_exist():
    # A pending edge that is gone must leave the allow-list (it would hide a new one).
    edges = layers.import_graph(PACKAGE)
    gone = [edge for edge in layers.PENDING_EDGES if edge[1] not in edges.get(edge[0], set())]
    assert not gone, f"remove from PENDING_EDGES in vpcframe/devtools/layers.py: {gone}"


def test_a_new_cycle_and_an_upward_import_are_caught(tmp_path):
    pkg = tmp_path / "vpcframe"
    (pkg / "config").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "types.py").write_text("def f():\n    from vpcframe.config import schema\n")
    (pkg / "config" / "__init__.py").write_text("")
    (pkg / "config" / "schema.py").write_text("from vpcframe import types\n")
    graph = layers.import_graph(pkg)
    assert graph["vpcframe.types"] == {"vpcframe.config.schema"}
    assert layers.cycles(graph) == [["vpcframe.config.schema", "vpcframe.types"]]
    assert layers.upward_imports(graph) == [("vpcframe.types", "vpcframe.config.schema")]


def test_the_check_imports_no_torch():
    code = ("import sys; from pathlib import Path; from vpcframe.devtools import layers; "
            f"layers.import_graph(Path({str(PACKAGE)!r})); print('torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
