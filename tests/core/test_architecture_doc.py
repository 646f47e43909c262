"""``docs/ARCHITECTURE.md`` matches the code: its signature table is the one generated from the
source (``python -m vpcframe.devtools.architecture``), every path it names exists, and every
module of ``vpcframe/`` is in its map (by its own path or a package above it)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from vpcframe.devtools import architecture

REPO = Path(__file__).resolve().parents[2]
DOC = REPO / "docs" / "ARCHITECTURE.md"
#: Where a backticked word of the doc is a path of this repository.
TOP_FOLDERS = ("vpcframe/", "docs/", "tests/", "bench/", "plugins/", "conf/")


def doc_paths() -> set[str]:
    """Every repository path the doc names in backticks (``vpcframe/cli/app.py: run_job`` names
    ``vpcframe/cli/app.py``); patterns with ``<...>`` or ``*`` are not paths."""
    paths = set()
    for word in re.findall(r"`([^`\n]+)`", DOC.read_text(encoding="utf-8")):
        word = word.split(":")[0].split(" ")[0].strip()
        if word.startswith(TOP_FOLDERS) and not any(c in word for c in "<>*"):
            paths.add(word)
    return paths


def test_the_signature_table_is_the_one_generated_from_the_code():
    changes = architecture.diff(DOC.read_text(encoding="utf-8"))
    assert not changes, (
        f"docs/ARCHITECTURE.md's signature table differs from the code; regenerate it with "
        f"`{architecture.COMMAND}` (from the repository root)\n{changes}")


def test_the_generator_reads_without_torch_and_check_agrees(tmp_path):
    """The generator parses the sources (it imports no torch) and ``--check`` flags a stale table."""
    code = ("import sys; from vpcframe.devtools.architecture import render_table; render_table(); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('torch', 'numpy', 'mlflow')))")
    done = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"

    stale = tmp_path / "ARCHITECTURE.md"
    stale.write_text(DOC.read_text(encoding="utf-8").replace("load_sessions(", "load_session(", 1))
    assert architecture.main(["--check", "--doc", str(stale)]) == 1
    assert architecture.main(["--doc", str(stale)]) == 0  # rewrites it
    assert architecture.main(["--check", "--doc", str(stale)]) == 0
    assert stale.read_text(encoding="utf-8") == DOC.read_text(encoding="utf-8")


def test_a_module_that_is_gone_is_left_out_and_a_new_stage_comes_in(monkeypatch, tmp_path):
    """Stage modules come and go (the table follows); a listed object that is gone is named."""
    (tmp_path / "vpcframe" / "stages").mkdir(parents=True)
    (tmp_path / "vpcframe" / "stages" / "extra.py").write_text(
        "from dataclasses import dataclass\n\n@dataclass\nclass Out:\n    n: int\n\n"
        "def stage(a: int, *, b: str = 'x') -> Out: ...\n\ndef _private(): ...\n")
    monkeypatch.setattr(architecture, "REPO", tmp_path)
    monkeypatch.setattr(architecture, "LISTED", ())
    assert architecture.render_table().splitlines()[2:] == [
        "| `vpcframe/stages/extra.py` | `dataclass Out(n: int)` |",
        "|  | `stage(a: int, *, b: str = 'x') -> Out` |"]


def test_a_listed_object_that_is_gone_is_named(monkeypatch):
    monkeypatch.setattr(architecture, "LISTED", (("vpcframe/groundtruth.py", "no_such_function"),))
    with pytest.raises(architecture.ArchitectureDocError, match=r"vpcframe/groundtruth.py: no 'no_such_f"):
        architecture.collect_rows()


def test_every_path_the_doc_names_exists():
    missing = sorted(p for p in doc_paths() if not (REPO / p).exists())
    assert not missing, f"docs/ARCHITECTURE.md names paths that do not exist: {missing}"


def test_every_vpcframe_module_is_in_the_map():
    named = {p.rstrip("/") for p in doc_paths()}
    unmapped = []
    for file in sorted((REPO / "vpcframe").rglob("*.py")):
        rel = file.relative_to(REPO)
        # The module itself, or one of its packages below vpcframe/ itself.
        candidates = {rel.as_posix()} | {parent.as_posix() for parent in rel.parents[:-2]}
        package = rel.parent.as_posix()
        if file.name == "__init__.py" and (package == "vpcframe"
                                           or any(p.startswith(package + "/") for p in named)):
            continue  # a package whose modules the map names
        if not candidates & named:
            unmapped.append(rel.as_posix())
    assert not unmapped, ("docs/ARCHITECTURE.md's module map leaves out (add the module or its "
                          f"package): {unmapped}")
