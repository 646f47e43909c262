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
