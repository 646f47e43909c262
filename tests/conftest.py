"""Fixtures shared by every test area."""

from __future__ import annotations

import os
import sys
import textwrap
from pathlib import Path
from typing import Callable

import pytest

# No test may reach a network or a display.
os.environ.setdefault("MPLBACKEND", "Agg")


def write_plugin_dist(
    root: Path,
    dist_name: str,
    version: str,
    entry_points: dict[str, dict[str, str]],
    modules: dict[str, str],
) -> Path:
    """Write a real, minimal installed distribution into ``root``: ``<dist>-<ver>.dist-info/``
    with METADATA and entry_points.txt, plus the given top-level modules. Putting ``root`` on
    ``sys.path`` (or PYTHONPATH) makes ``importlib.metadata`` find it like a pip install."""
    root.mkdir(parents=True, exist_ok=True)
    info = root / f"{dist_name.replace('-', '_')}-{version}.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist_name}\nVersion: {version}\n")
    lines = []
    for group, eps in entry_points.items():
        lines.append(f"[{group}]")
        lines.extend(f"{name} = {value}" for name, value in eps.items())
        lines.append("")
    (info / "entry_points.txt").write_text("\n".join(lines))
    for module, source in modules.items():
        (root / f"{module}.py").write_text(textwrap.dedent(source))
    return root


@pytest.fixture
def plugin_dist(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Callable[..., Path]:
    """Create a throw-away distribution on ``sys.path`` and refresh the plugin registry.

    Usage: ``plugin_dist("my-dist", "0.3", {"vpcframe.strategies": {"mine": "my_mod:Mine"}},
    {"my_mod": "source code"})`` returns the folder (also usable as PYTHONPATH for a
    subprocess). The registry is refreshed again after the test.
    """
    from vpcframe.plugins.registry import get_registry

    created: list[str] = []

    def make(dist_name, version, entry_points, modules) -> Path:
        root = write_plugin_dist(tmp_path / f"site-{dist_name}", dist_name, version,
                                 entry_points, modules)
        monkeypatch.syspath_prepend(str(root))
        created.extend(modules)
        get_registry(refresh=True)
        return root

    yield make
    for module in created:
        sys.modules.pop(module, None)
    get_registry(refresh=True)


@pytest.fixture(scope="session")
def shared_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A cache folder (worlds, decoded images, features) shared by the tests of one session,
    so the tiny synthetic world is generated once."""
    return tmp_path_factory.mktemp("vpcframe-cache")


#: Test folders whose slow tests (whole jobs in subprocesses: signals, resume, sweeps on real
#: launchers and services, discovery rounds) are marked ``long``: ``make test`` leaves them out
#: to stay within its budget, ``make test-long`` (run by ``.ci/run``) runs them.
LONG_AREAS = ("reliability", "scale", "discovery")


def pytest_collection_modifyitems(config, items):
    tests_dir = Path(__file__).resolve().parent
    for item in items:
        try:
            area = Path(str(item.path)).resolve().relative_to(tests_dir).parts[0]
        except ValueError:
            continue
        if area in LONG_AREAS and item.get_closest_marker("slow") is not None:
            item.add_marker(pytest.mark.long)
