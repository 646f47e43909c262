"""Sources of throw-away plugin modules, for the distributions the tests install
(``plugin_dist`` in ``tests/conftest.py``, ``write_plugin_dist``)."""

from __future__ import annotations

import textwrap

_STRATEGY = '''\
from dataclasses import dataclass
import numpy as np
from vpcframe.plugins.contracts import Strategy, StrategyConfig
{imports}

@dataclass
class {config}(StrategyConfig):
{fields}

class {name}(Strategy):
{doc}    config_class = {config}
{attributes}
    def partition(self, poses, features, seed):
{partition}
'''


def _indent(text: str, spaces: int) -> str:
    return textwrap.indent(textwrap.dedent(text).strip("\n"), " " * spaces)


def strategy_module(name: str, partition: str, *, fields: str = "K: int = 2", doc: str = "",
                    attributes: str = "", imports: str = "", config: str | None = None) -> str:
    """The source of a module defining the strategy class ``name`` (a plain
    :class:`~vpcframe.plugins.contracts.Strategy`) and its config dataclass ``config``
    (``<name>Config`` by default) with ``fields`` (one ``key: type = default`` a line).
    ``partition`` is the body of ``partition(self, poses, features, seed)``; ``attributes``
    are class attributes after ``config_class``; ``imports`` extra import lines."""
    return _STRATEGY.format(
        name=name, config=config or f"{name}Config", imports=textwrap.dedent(imports).strip(),
        fields=_indent(fields, 4), doc=f'    """{doc}"""\n' if doc else "",
        attributes=_indent(attributes, 4) + "\n" if attributes else "",
        partition=_indent(partition, 8))


def write_source_package(folder, dist: str, entry_points: dict[str, dict[str, str]],
                         modules: dict[str, str], *, version: str = "1.0",
                         tests: dict[str, str] | None = None):
    """Write a pip-installable source folder of the distribution ``dist``: a ``pyproject.toml``
    (setuptools, the given entry points, the top-level ``modules``) plus ``modules`` as files
    and ``tests`` under ``tests/``; return the folder. Install it as a user would, e.g. with
    :func:`pip_install_target`."""
    from pathlib import Path

    folder = Path(folder)
    (folder / "tests").mkdir(parents=True, exist_ok=True)
    tables = "\n".join(f'[project.entry-points."{group}"]\n'
                       + "".join(f'{name} = "{value}"\n' for name, value in eps.items())
                       for group, eps in entry_points.items())
    (folder / "pyproject.toml").write_text(
        '[build-system]\nrequires = ["setuptools>=68"]\nbuild-backend = "setuptools.build_meta"\n\n'
        f'[project]\nname = "{dist}"\nversion = "{version}"\ndependencies = ["vpcframe"]\n\n'
        f'{tables}\n[tool.setuptools]\npy-modules = {sorted(modules)!r}\n'.replace("'", '"'))
    for module, source in modules.items():
        (folder / f"{module}.py").write_text(textwrap.dedent(source))
    for name, source in (tests or {}).items():
        (folder / "tests" / name).write_text(textwrap.dedent(source))
    return folder


def pip_install_target(folder, site) -> None:
    """``pip install --no-deps --target site folder`` with this interpreter (no index used)."""
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                           "--no-build-isolation", "--target", str(site), str(folder)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
